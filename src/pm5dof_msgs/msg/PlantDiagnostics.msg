# Health of the plant loop; published on change and at the end of a run.
std_msgs/Header header
uint64 sample                # sample index k the report refers to
string mode                  # "lockstep" or "realtime"
uint64 samples               # samples integrated so far
uint64 late_commands         # realtime: command arrived after its deadline
uint64 missing_commands      # realtime: no command for the sample, the previous one held
uint64 rejected_commands     # commands refused (not finite or above the force limit)
string status                # "running", "finished", or the reason the run stopped

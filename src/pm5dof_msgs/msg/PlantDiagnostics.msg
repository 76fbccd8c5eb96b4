# Health of the plant loop; published every 100 samples, on change and at the end of a run.
uint8 STARTING=0             # status values
uint8 RUNNING=1
uint8 FINISHED=2             # every sample of the run integrated
uint8 STOPPED=3              # the plant stopped the run (end stop, state not finite, command timeout): see reason
uint8 INTERRUPTED=4          # SIGINT or SIGTERM before the end

std_msgs/Header header
uint64 sample                # sample index k the report refers to
string mode                  # "lockstep" or "realtime"
uint64 samples               # samples integrated so far
uint64 late_commands         # realtime: command arrived after its deadline
uint64 missing_commands      # realtime: no command for the sample, the previous one held
uint64 rejected_commands     # commands refused (not finite or above the force limit)
uint8 status                 # one of the constants above
string reason                # why the run stopped or was interrupted (empty while running and when finished)

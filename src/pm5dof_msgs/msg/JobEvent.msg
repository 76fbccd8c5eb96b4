# What a job did (the trajectory node's job server, /pm5dof/jobs): one message per event, stamped with the sample
# time it refers to (the job's start, its end, or the newest sample when it was refused), so that a bag holds every
# job with its program.
std_msgs/Header header
uint64 sample                # the sample the event refers to
string job                   # the job's name
string event                 # queued | refused | started | completed | canceled | aborted
string source                # where the program came from (a file's path)
string program               # the program's text (on queued; empty otherwise)
float64 cycle_time           # s: the planned cycle time
float64 rms_error            # m: completed or canceled, RMS of |p_estimate - p_reference| over the job
float64 max_error            # m: the largest
string message               # the reason (refused, canceled, aborted) or the plan's report

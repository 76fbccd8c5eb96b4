# What a job did (the trajectory node's job server, /pm5dof/jobs): one message per event, stamped with the sample
# time it refers to, so that a bag holds every job with what it takes to plan it again (pm5dof_trajectory.jobs.
# JobReplay: the scene's path ahead, the tests' replay of a bag's references).
std_msgs/Header header
uint64 sample                # the sample the event refers to
uint32 number                # the job's number in the run (1, 2, ...; 0: refused before it had one)
string job                   # the job's name
string event                 # queued | refused | started | stopping | completed | canceled | aborted
string source                # where the program came from (a file's path)
string program               # queued: the program's text (else empty)
string format                # queued: gcode | csv | yaml
string settings              # queued: the signal's parameters for it, a YAML mapping
float64[5] start_pose        # started: the pose it was planned from (m, m, m, rad, rad)
float64 time                 # started: its start (s); stopping: when its stop begins (s, the cancel taken)
float64 cycle_time           # s: the planned cycle time
float64 rms_error            # m: completed or canceled, RMS of |p_estimate - p_reference| over the job
float64 max_error            # m: the largest
string message               # the reason (refused, canceled, aborted) or the plan's report

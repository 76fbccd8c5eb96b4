# The machine in 3D and the live view: the scene node (pm5dof_view.node), which every run has and
# records, and the Foxglove bridge (pm5dof_view.bridge_node) that scripts/run.sh --view starts.
/**/scene:
  ros__parameters:
    display_rate: 30.0        # frames a second of wall time (Hz): at each, the newest truth sample is drawn
    ahead: 1.0                # seconds of the reference drawn ahead of the tool point o'
    trail: 3.0                # seconds of the path travelled drawn behind it
    path_points: 60           # points of the path ahead
/**/bridge:
  ros__parameters:
    host: 127.0.0.1           # the WebSocket server's address (scripts/run.sh --view-host)
    port: 8765                # and port, 1-65535 (--view-port)
    stream_rate: 50.0         # Hz: each 1 kHz topic is sent to the browser at most this often (its newest)
    message_backlog: 1024     # messages queued per client; a client that lags loses the oldest, never the run
    linger: 1.0               # seconds it keeps serving after the run's end
    allow_set: false          # let clients set the controller's parameters off 127.0.0.1 (--view-allow-set)

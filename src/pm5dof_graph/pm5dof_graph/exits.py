"""What a node's exit code says: the one place these numbers get their meaning (the nodes set them, the spin
returns them, the supervisor reads them)."""
from __future__ import annotations

DONE = 0           # its work is done
CONFIG = 2         # a bad parameter or params file: refused before it ran
FAILED = 3         # the run failed: the plant stopped it (a timeout, an end stop), a law raised, the bag is incomplete
DISK = 4           # the recorder could not write its bag (its disk): the part written stays readable
INTERRUPTED = 130  # SIGINT or SIGTERM before it was done

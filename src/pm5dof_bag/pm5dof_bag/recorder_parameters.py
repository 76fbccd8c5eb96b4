"""The recorder node's parameters (pm5dof_bag.recorder), declared without rclpy (``pm5dof_graph.nodes``)."""
from __future__ import annotations

from pm5dof_graph.params import START_TIMEOUT, WITH_SCENE, Param

from .writer import CHUNK_SIZE

PARAMETERS = (
    Param("output", kind=str, default="", description="folder of the bag to write (must not exist or be empty)"),
    Param("run_info", kind=str, default="{}", description="JSON object stored in the bag metadata (custom_data)"),
    Param("finish_timeout", default=10.0, minimum=0.0, maximum=600.0,
          description="seconds to wait for the last messages after the plant's end"),
    Param("chunk_size", kind=int, default=CHUNK_SIZE, minimum=4096, maximum=64 * 1024 * 1024,
          description="bytes of messages in each MCAP chunk: larger chunks index with less memory over a long "
                      "run; a recorder killed mid-run leaves its bag readable up to its last complete chunk"),
    WITH_SCENE,
    START_TIMEOUT,
)
RECORD_ITSELF = ("output", "run_info")  # the recorder's parameters that hold the record itself


def recorded_parameters(effective: dict) -> dict:
    """Each node's effective parameters as a run records them (run.json, the bag): without the recorder's own
    output and run_info, which hold the record itself."""
    return {node: {key: value for key, value in values.items() if key not in RECORD_ITSELF}
            for node, values in effective.items()}

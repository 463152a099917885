"""The run log's format: one MCAP file per run, JSON messages with a JSON schema per topic.

Topics (fields and units in docs/LOG.md):

    /atcctl/run        once, first: format version, controller, layers, scenario source and model
    /atcctl/plant      every plant step: the states of the aircraft present and the inputs applied
    /atcctl/plan       every plan of every layer (the predicted trajectory and its inputs)
    /atcctl/setpoints  every setpoint update of a bi-level controller
    /atcctl/solve      every solve's statistics
    /atcctl/event      loss of separation, intrusion, arrival, solver failure, interruption, …
    /atcctl/metrics    once, last: the final metrics document
    /foxglove/scene    foxglove.SceneUpdate, at most every 10 s of simulated time, so that the
                       file opens in Foxglove as a picture (coordinates in km there)

Log and publish times are nanoseconds of *simulated* time, so the same calls always give the
same bytes. The package: ``format`` (this), ``jsonenc`` (JSON values and the model as JSON),
``schemas``, ``scene`` (the Foxglove picture), ``writer`` and ``reader``; ``mcap_log`` is the
public face.
"""

from __future__ import annotations

from typing import Final

FORMAT_VERSION: Final = 1
CHUNK_SIZE: Final = 32 * 1024  # bytes of uncompressed records per chunk
SCENE_PERIOD_MS: Final = 10_000  # at most one scene update per 10 s of simulated time

TOPIC_RUN: Final = "/atcctl/run"
TOPIC_PLANT: Final = "/atcctl/plant"
TOPIC_PLAN: Final = "/atcctl/plan"
TOPIC_SETPOINTS: Final = "/atcctl/setpoints"
TOPIC_SOLVE: Final = "/atcctl/solve"
TOPIC_EVENT: Final = "/atcctl/event"
TOPIC_METRICS: Final = "/atcctl/metrics"
TOPIC_SCENE: Final = "/foxglove/scene"
TOPICS: Final = (
    TOPIC_RUN,
    TOPIC_PLANT,
    TOPIC_PLAN,
    TOPIC_SETPOINTS,
    TOPIC_SOLVE,
    TOPIC_EVENT,
    TOPIC_METRICS,
    TOPIC_SCENE,
)

MAGIC: Final = b"\x89MCAP0\r\n"
NS_PER_MS: Final = 1_000_000
SOLVE_KEYS: Final = ("t_ms", "layer", "role", "aircraft")


class LogError(Exception):
    """A file that is not an atcctl run log, or one this version cannot read."""


class LogBusyError(LogError):
    """The log's file is being written by another run (it holds the file's lock)."""

    def __init__(self, path: str) -> None:
        super().__init__(
            f"the log '{path}' is being written by another run; wait for that run to end, or "
            "give this one another --out"
        )
        self.path = path


class LogWriteError(Exception):
    """The log could not be written (a full disk, a file size limit, an I/O error): what was
    written before stays readable up to its last complete chunk."""

    def __init__(self, path: str, cause: OSError) -> None:
        why = cause.strerror or str(cause)
        super().__init__(f"cannot write the log '{path}': {why}")
        self.path = path
        self.cause = cause

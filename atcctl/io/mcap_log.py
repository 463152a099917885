"""The run log, one MCAP file per run: the public face of :mod:`atcctl.io`. The format and its
topics are in :mod:`atcctl.io.format` (fields and units in docs/LOG.md); the rest of the package
is ``jsonenc`` (JSON values, the model as JSON), ``schemas``, ``scene`` (the Foxglove picture),
``writer`` and ``reader``."""

from atcctl.io.format import CHUNK_SIZE, FORMAT_VERSION, SCENE_PERIOD_MS, TOPICS, LogError
from atcctl.io.jsonenc import scenario_to_json
from atcctl.io.reader import LoggedRun, read_log
from atcctl.io.schemas import topic_schema
from atcctl.io.writer import LogWriter

__all__ = [
    "CHUNK_SIZE",
    "FORMAT_VERSION",
    "SCENE_PERIOD_MS",
    "TOPICS",
    "LogError",
    "LogWriter",
    "LoggedRun",
    "read_log",
    "scenario_to_json",
    "topic_schema",
]

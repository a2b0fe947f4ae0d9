"""Flight recordings (Rerun ``.rrd``): the only package that imports ``rerun``.

One recording per flight, and reading one back. Frames and units: world
frame (x East, y North, z up), SI units; attitudes in world/FLU.

Modules:

- `paths`: the timeline, `time_ns` stamps, the entity-path table and the
  suffixes of a plan logged again, colours, `to_json`;
- `scene`, `planned`, `ticks`, `scene_ticks`, `styles`: what the writer
  draws of the mission, the flight plan and each flown tick, and how;
  `exit_signal`: SIGTERM unwinding while a recorder is open;
- `writer`: `FlightRecorder`, its tick buffer, flush thread and SIGTERM
  handling; `compaction`: the rewrite with merged chunks at close;
- `reader`: `read_recording` -> `RecordedFlight` (killed writers included),
  `recording_entity_paths`;
- `swarm`: `record_swarm`, a swarm flight's recording;
- `report`: the thesis' figures from a recording (matplotlib);
- `layout/`: the default viewer layout (`blueprint`: `flight_blueprint`
  and its `LayoutFacts`; `extent`, `framing`, `plot_marks`,
  `summary_panel`);
- `viewing/`: opening a recording (`viewer`: `viewer_command` and
  `verify_recording`; `web_viewer`, ``offboard view --web``; `render`,
  screenshots under Xvfb; `browser_check`, headless Chromium).
"""

from offboard.recording.layout.blueprint import flight_blueprint
from offboard.recording.paths import (
    AXES,
    EULER,
    REPLANS_PATH,
    TIMELINE,
    FloatArray,
    planned_path,
    planned_series,
    replan_series,
    segments_document,
    sigma_series,
    time_ns,
    to_json,
)
from offboard.recording.planned import PATH_SAMPLES
from offboard.recording.reader import (
    RecordedFlight,
    RecordedSegment,
    read_recording,
    recording_entity_paths,
)
from offboard.recording.scene_ticks import THRUST_ARROW_M
from offboard.recording.styles import VEHICLE_HALF_SIZE
from offboard.recording.swarm import SWARM_COLORS, record_swarm, swarm_vehicle_path
from offboard.recording.ticks import euler_world_deg
from offboard.recording.viewing.viewer import (
    DEFAULT_VIEWER_URL,
    verify_recording,
    viewer_command,
)
from offboard.recording.writer import FLUSH_TIMEOUT_S, FlightRecorder

__all__ = [
    "AXES",
    "DEFAULT_VIEWER_URL",
    "EULER",
    "FLUSH_TIMEOUT_S",
    "FlightRecorder",
    "FloatArray",
    "PATH_SAMPLES",
    "REPLANS_PATH",
    "RecordedFlight",
    "RecordedSegment",
    "SWARM_COLORS",
    "THRUST_ARROW_M",
    "TIMELINE",
    "VEHICLE_HALF_SIZE",
    "euler_world_deg",
    "flight_blueprint",
    "planned_path",
    "planned_series",
    "read_recording",
    "record_swarm",
    "recording_entity_paths",
    "replan_series",
    "segments_document",
    "sigma_series",
    "swarm_vehicle_path",
    "time_ns",
    "to_json",
    "verify_recording",
    "viewer_command",
]

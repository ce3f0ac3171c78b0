"""Bounds of what a client may ask of captures and the robot, named once for the API and the portal."""

# Periodic fetching (the model's validators and check constraint too).
PERIOD_MIN_S = 0.5
PERIOD_MAX_S = 86_400

# One drive command: speed as a fraction of the robot's top speed, duration in milliseconds.
DRIVE_SPEED_MIN = 0.0
DRIVE_SPEED_MAX = 1.0
DRIVE_SPEED_DEFAULT = 0.5
DRIVE_DURATION_MAX_MS = 60_000
DRIVE_DURATION_DEFAULT_MS = 500

# Camera settings sent to the robot (the robot may allow less, and says so).
EXPOSURE_MIN_US = 1
EXPOSURE_MAX_US = 1_000_000
GAIN_MIN = 0
GAIN_MAX = 64
FRAME_SIDE_MIN_PX = 16
FRAME_SIDE_MAX_PX = 10_000

# An uploaded frame, and the least of the camera figures given with it.
MAX_FRAME_BYTES = 64 * 1024 * 1024
UPLOAD_FOCAL_MIN_PX = 1
UPLOAD_ROW_TIME_MIN_US = 0.01
UPLOAD_HEIGHT_MIN_M = 0.01
UPLOAD_EXPOSURE_MIN_US = 0

# Asking the robot whether it answers, for a page that waits for the answer (seconds).
ROBOT_PROBE_TIMEOUT_S = 2.0
# The status light on every page: a shorter question (seconds), its answer kept this long (seconds).
ROBOT_CHECK_TIMEOUT_S = 0.8
ROBOT_CHECK_TTL_S = 10.0

"""aiactl: adaptive-interaction (AIA) PI control of pneumatic actuators."""

__version__ = "0.1.0"

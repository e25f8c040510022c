"""musclerun: self-organized control of muscle-driven robots in MuJoCo, logged to MCAP."""

__version__ = "0.2.0"

"""lsacpid: self-adaptive LSAC-PID line following (paper reproduction and beyond)."""

__version__ = "0.1.0"

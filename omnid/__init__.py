"""omnid: SocketCAN emulator of a three-wheeled omnidirectional robot's motor controllers."""

__version__ = "0.1.0"

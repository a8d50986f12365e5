"""glconform: conformance and golden-image tests for OpenGL rasterization and fixed-function lighting."""

__version__ = "0.1.0"

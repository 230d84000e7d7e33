"""raylab: a ray-traced testbed for the classic illumination models taught with OpenGL."""

__version__ = "0.1.1"

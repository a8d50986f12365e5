"""Backends for third-party rasterizers that ship with glconform (registered through the glconform.backends entry
points)."""

"""The textbook algorithms of the seed slides (DDA, Bresenham, edge walking) as backends."""

from .backends import BresenhamBackend, ClassicBackend, DDABackend, EdgeWalkBackend

__all__ = ["ClassicBackend", "DDABackend", "BresenhamBackend", "EdgeWalkBackend"]

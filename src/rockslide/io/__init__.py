"""Results on disk and progress on the terminal (leaves: the core never imports them)."""

from .progress import make_progress
from .store import RunStore

__all__ = ["RunStore", "make_progress"]

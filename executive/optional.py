"""Optional dependencies, guarded in one place with an install hint."""

from __future__ import annotations

from executive.errors import RecordingError


def import_rerun(path: str = ""):
    try:
        import rerun as rr
    except ImportError as e:
        raise RecordingError(path, f"rerun-sdk is not installed ({e}); pip install rerun-sdk==0.41.0") from None
    return rr

"""Optional numpy views of a frame report (numpy is never required by the rest of uvdar)."""

from __future__ import annotations

from .wire import FrameReport


def targets_array(report: FrameReport):
    """The report's targets as a numpy structured array (one row per target), fields as in
    TargetRecord; bearings are (3,) float32 sub-arrays. Needs numpy."""
    try:
        import numpy as np
    except ImportError:
        raise ImportError("uvdar.arrays needs numpy: apt-get install python3-numpy, or pip install 'uvdar[numpy]'") \
            from None
    dtype = np.dtype([("track_id", "<u4"), ("signal_id", "<i2"), ("target_id", "<i2"), ("confidence", "<f4"),
                      ("x", "<f4"), ("y", "<f4"), ("bearing_camera", "<f4", (3,)), ("bearing_body", "<f4", (3,)),
                      ("peak", "<u2"), ("flags", "<u2"), ("age_frames", "<u4")])
    return np.array([(t.track_id, t.signal_id, t.target_id, t.confidence, t.x, t.y, t.bearing_camera, t.bearing_body,
                      t.peak, t.flags, t.age_frames) for t in report.targets], dtype=dtype)


__all__ = ["targets_array"]

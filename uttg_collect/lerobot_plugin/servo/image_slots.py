"""Camera images from the servo process to LeRobot's, through shared memory instead of the pipe.

Why: a 640x480 RGB frame is 0.9 MB; sent through a ``multiprocessing`` pipe it is pickled and written in
64 kB pieces, each re-slicing the rest of the buffer with the GIL held — measured 2.4 ms p99 servo lateness
at 200 Hz with one camera at 30 Hz, against 0.8 ms without images. Here each camera key of the inner robot's
``observation_features`` (a ``(H, W, C)`` tuple) has one shared segment; the servo process copies the frame
in and sends only the key, LeRobot's process copies it out while it still holds the request lock, so one
segment per camera is enough. A frame of another shape or dtype than declared goes through the pipe.
"""

from __future__ import annotations

import math
from multiprocessing import shared_memory
from typing import Any

import numpy as np

#: what replaces an image in an observation sent through the pipe
IN_SLOT = "__uttg_servo_image_slot__"


class ImageSlots:
    """One shared uint8 segment per camera key; created by the servo process, attached by LeRobot's."""

    def __init__(self, layout: dict[str, tuple[str | None, tuple[int, ...]]]) -> None:
        """``layout``: camera key -> (segment name, or None to create it; image shape)."""
        self._owner = any(name is None for name, _ in layout.values())
        self._shm: dict[str, shared_memory.SharedMemory] = {}
        self._views: dict[str, np.ndarray] = {}
        for key, (name, shape) in layout.items():
            shm = (
                shared_memory.SharedMemory(create=True, size=max(1, math.prod(shape)))
                if name is None
                else shared_memory.SharedMemory(name=name)
            )
            self._shm[key] = shm
            self._views[key] = np.ndarray(shape, dtype=np.uint8, buffer=shm.buf)

    @classmethod
    def for_features(cls, observation_features: dict[str, Any]) -> ImageSlots:
        """Servo side: a new segment per camera key (a ``(H, W, C)`` tuple) of ``observation_features``."""
        return cls(
            {k: (None, tuple(int(n) for n in v)) for k, v in observation_features.items() if isinstance(v, tuple)}
        )

    @property
    def layout(self) -> dict[str, tuple[str | None, tuple[int, ...]]]:
        """What LeRobot's side attaches with."""
        return {key: (self._shm[key].name, view.shape) for key, view in self._views.items()}

    def pack(self, obs: dict[str, Any]) -> dict[str, Any]:
        """Servo side: each declared image into its segment, replaced by a marker."""
        out = dict(obs)
        for key, view in self._views.items():
            image = obs.get(key)
            if isinstance(image, np.ndarray) and image.shape == view.shape and image.dtype == np.uint8:
                np.copyto(view, image)
                out[key] = IN_SLOT
        return out

    def unpack(self, obs: dict[str, Any]) -> dict[str, Any]:
        """LeRobot side: markers replaced by copies of the segments."""
        for key, value in obs.items():
            if isinstance(value, str) and value == IN_SLOT:
                obs[key] = self._views[key].copy()
        return obs

    def close(self) -> None:
        self._views.clear()
        for shm in self._shm.values():
            shm.close()
            if self._owner:
                shm.unlink()
        self._shm.clear()

"""A sim robot's cameras, rendered on one worker thread as soon as the scene they show is final.

Why: in LeRobot's loop (``get_observation``, ``get_action``, ``send_action``, write the frame, sleep) the
observation after a ``send_action`` is fully determined when that call returns: nothing moves the physics
until the next ``send_action`` or reset. Starting its render right then overlaps the ~13 ms of software GL
(MuJoCo releases the GIL inside ``mjr_render``/``mjr_readPixels``) with LeRobot's frame writing and the
teleoperator's ``get_action``, and ``get_observation`` only collects the images. They are exactly the
synchronous ones (same renderers, same ``MjData`` state): each render is tagged with the state version it
shows and handed out only for that version; any other state is rendered on demand.

Every GL call (context creation, rendering, freeing) runs on the worker thread: an EGL or OSMesa context is
current on one thread at a time. The owner calls :meth:`RenderAhead.settle` before it writes to the
``MjData`` (a step, a reset), so the worker never reads a state that is being changed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np

#: camera key -> (CameraRig, MuJoCo camera name); several keys may share a rig
Views = Mapping[str, tuple[Any, str]]
Images = dict[str, np.ndarray]


def render_views(views: Views, data: Any) -> Images:
    """One image per camera key of the current state of ``data`` (the synchronous path, also the worker's)."""
    return {key: rig.render(data, [name])[name] for key, (rig, name) in views.items()}


def close_views(views: Views) -> None:
    for rig in {id(rig): rig for rig, _ in views.values()}.values():
        rig.close()


class RenderAhead:
    """Owns the camera rigs on a worker thread; renders a state ahead of the request for it."""

    def __init__(self, build: Callable[[], Views]) -> None:
        """``build`` creates the rigs; it runs on the worker so their GL contexts belong to that thread."""
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="uttg-cameras")
        try:
            self._views: Views = self._pool.submit(build).result()
        except BaseException:
            self._pool.shutdown(wait=True)
            raise
        self._ahead: tuple[int, Future[Images]] | None = None

    def start(self, data: Any, version: int) -> None:
        """Begin rendering ``data`` as it is now (state ``version``); the owner must not write it until settled."""
        self.settle()
        self._ahead = (version, self._pool.submit(render_views, self._views, data))

    def images(self, data: Any, version: int) -> Images:
        """The images of state ``version`` (the current one): the render started for it, else a new one."""
        ahead, self._ahead = self._ahead, None
        if ahead is not None:
            started, future = ahead
            if started == version:
                return future.result()
            _wait_quietly(future)
        return self._pool.submit(render_views, self._views, data).result()

    def settle(self) -> None:
        """Wait for the render in flight, dropping its images: the state it shows is about to change."""
        ahead, self._ahead = self._ahead, None
        if ahead is not None:
            _wait_quietly(ahead[1])

    def close(self) -> None:
        """Finish the render in flight, free every GL context on the worker, stop the worker."""
        self.settle()
        views, self._views = self._views, {}
        try:
            self._pool.submit(close_views, views).result()
        finally:
            self._pool.shutdown(wait=True)


def _wait_quietly(future: Future[Images]) -> None:
    """Wait for a render whose images nobody wants; its error (if any) recurs on the next render requested."""
    try:
        future.result()
    except Exception:  # noqa: BLE001 - the dropped render's failure is not this caller's
        pass

"""Write recordings as LeRobot v3 datasets, one crash-safe episode at a time.

Each saved episode is *committed*: its UTTG record is written, LeRobot saves the episode, the dataset is
finalized (every parquet file closed with its footer, episode metadata flushed), ``commit.json`` and backups
are written, and the dataset is reopened with ``LeRobotDataset.resume`` for the next episode. So after a
SIGKILL at any instant every saved episode loads with ``LeRobotDataset`` (at worst after
:func:`~uttg_collect.dataset.recovery.repair`, which ``--resume true`` runs), at the price of one data, video
and metadata file per episode and ~0.3 s per save. Frames are encoded to video while recording (streaming
encoder with back-pressure, see :mod:`streaming`). Write errors raise :class:`DatasetWriteError` naming the
root; the episodes saved before stay intact.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from uttg_collect.dataset.episode_store import append_session, write_commit, write_episode_record
from uttg_collect.dataset.errors import DatasetExistsError, DatasetIncompatibleError, DatasetWriteError
from uttg_collect.dataset.features import ACTION, STATE, build_features, image_key

logger = logging.getLogger(__name__)

os.environ.setdefault("SVT_LOG", "1")  # SVT-AV1 prints a banner per episode otherwise


def _quiet_datasets() -> None:
    """No per-episode "Map:" bars from ``datasets`` (LeRobot re-enables them after some calls), no encoder
    summaries from libav on stderr."""
    import av
    import datasets

    datasets.disable_progress_bars()
    av.logging.set_level(av.logging.ERROR)
    av.logging.set_libav_level(av.logging.ERROR)  # LeRobot's encoder threads restore libav's own logging


class FrameLike(Protocol):
    """A frame as the pipeline produces it (``uttg_collect.pipeline.frames.Frame``)."""

    index: int
    state: np.ndarray
    action: np.ndarray
    images: dict[str, np.ndarray]


@dataclass
class DatasetSpec:
    repo_id: str
    root: Path
    fps: int
    robot_type: str
    action_names: tuple[str, ...]
    cameras: tuple[str, ...]
    height: int
    width: int
    task: str
    video: bool = True
    vcodec: str = "h264"
    #: encoder speed preset (None = the codec's default)
    vpreset: str | None = "veryfast"
    encoder_threads: int | None = None
    encoder_queue: int = 100

    @property
    def features(self) -> dict[str, dict]:
        return build_features(self.action_names, self.cameras, self.height, self.width, self.video)


def _write_error(spec: DatasetSpec, what: str, err: BaseException, saved: int) -> DatasetWriteError:
    return DatasetWriteError(
        f"{what} in {spec.root} failed ({type(err).__name__}: {err}). Recording stopped; the {saved} episode(s) "
        f"saved before are intact. Free space or fix permissions, then continue with "
        f"`uttg-record --resume true --dataset.root {spec.root}`"
    )


class DatasetRecorder:
    """A LeRobot dataset being recorded (see module docstring); also a :class:`FrameSink`."""

    def __init__(self, spec: DatasetSpec, resume: bool = False) -> None:
        _quiet_datasets()
        self.spec = spec
        self.root = Path(spec.root)
        self._encoder = None
        if spec.video and spec.cameras:
            from lerobot.configs.video import RGBEncoderConfig

            preset = {"preset": spec.vpreset} if spec.vpreset else {}
            self._encoder = RGBEncoderConfig(vcodec=spec.vcodec, **preset)
        if resume:
            self._ds = self._resume_existing()
        else:
            if self.root.exists() and any(self.root.iterdir()):
                raise DatasetExistsError(
                    f"dataset root {self.root} already exists; pass --resume true to repair and continue it, "
                    "or choose another --dataset.root"
                )
            if self.root.exists():
                self.root.rmdir()  # LeRobot creates the root itself and refuses an existing one
            self._ds = self._create()
        self.next_index = int(self._ds.meta.total_episodes)
        self.frames_total = int(self._ds.meta.total_frames)
        self._frames_in_episode = 0
        self._broken = False

    # ---- opening --------------------------------------------------------------------------------------
    def _create(self):
        from uttg_collect.dataset.streaming import UttgLeRobotDataset

        try:
            ds = UttgLeRobotDataset.create(
                self.spec.repo_id,
                self.spec.fps,
                self.spec.features,
                root=self.root,
                robot_type=self.spec.robot_type,
                use_videos=self.spec.video,
                video_backend="pyav",
                rgb_encoder=self._encoder,
                streaming_encoding=bool(self._encoder),
                encoder_queue_maxsize=self.spec.encoder_queue,
                encoder_threads=self.spec.encoder_threads,
                metadata_buffer_size=1,
            )
        except OSError as err:
            raise _write_error(self.spec, "creating the dataset", err, 0) from err
        write_commit(self.root, 0, 0)
        return ds

    def _reopen(self):
        from uttg_collect.dataset.streaming import UttgLeRobotDataset

        return UttgLeRobotDataset.resume(
            self.spec.repo_id,
            root=self.root,
            video_backend="pyav",
            rgb_encoder=self._encoder,
            streaming_encoding=bool(self._encoder),
            encoder_queue_maxsize=self.spec.encoder_queue,
            encoder_threads=self.spec.encoder_threads,
        )

    def _resume_existing(self):
        from uttg_collect.dataset.recovery import repair

        if not (self.root / "meta" / "info.json").exists() and not (self.root / "meta" / "uttg").exists():
            raise DatasetIncompatibleError(
                f"--resume true: {self.root} is not a dataset recorded by uttg-record (no meta/info.json); "
                "check --dataset.root"
            )
        report = repair(self.root)
        logger.info(report.summary())
        self._check_compatible()
        return self._reopen()

    def _check_compatible(self) -> None:
        import json

        info = json.loads((self.root / "meta" / "info.json").read_text(encoding="utf-8"))
        problems = []
        if int(info.get("fps", -1)) != int(self.spec.fps):
            problems.append(f"fps {info.get('fps')} != {self.spec.fps}")
        if info.get("robot_type") != self.spec.robot_type:
            problems.append(f"robot {info.get('robot_type')!r} != {self.spec.robot_type!r}")
        theirs = {
            k: (tuple(v.get("shape", ())), v.get("dtype"), v.get("names"))
            for k, v in info.get("features", {}).items()
            if k in (STATE, ACTION) or k.startswith("observation.")
        }
        ours = {k: (tuple(v["shape"]), v["dtype"], v["names"]) for k, v in self.spec.features.items()}
        if theirs != ours:
            problems.append(f"features {sorted(theirs)} (shapes/names) != {sorted(ours)}")
        if problems:
            raise DatasetIncompatibleError(
                f"cannot resume {self.root}: it was recorded with different settings ({'; '.join(problems)}). "
                "Use the same --robot, --dataset.fps, --sim.cameras and image size, or another --dataset.root"
            )

    # ---- frames and episodes ------------------------------------------------------------------------------
    def add_frame(self, frame: FrameLike) -> None:
        entry: dict = {
            STATE: np.asarray(frame.state, dtype=np.float32),
            ACTION: np.asarray(frame.action, dtype=np.float32),
            "task": self.spec.task,
        }
        for camera in self.spec.cameras:
            entry[image_key(camera)] = frame.images[camera]
        try:
            self._ds.add_frame(entry)
        except (OSError, RuntimeError) as err:
            self._abandon()
            raise _write_error(
                self.spec, f"writing frame {frame.index} of episode {self.next_index}", err, self.next_index
            ) from err
        self._frames_in_episode += 1

    @property
    def frames_in_episode(self) -> int:
        return self._frames_in_episode

    def save_episode(self, meta: dict, arrays: dict[str, np.ndarray]) -> int:
        """Commit the buffered frames as the next episode (see module docstring); returns its index."""
        index = self.next_index
        if self._frames_in_episode == 0:
            raise ValueError(f"episode {index} has no frames; nothing to save")
        try:
            write_episode_record(self.root, index, meta, arrays)
            _quiet_datasets()
            self._ds.save_episode()
            self._ds.finalize()
            self.frames_total += self._frames_in_episode
            write_commit(self.root, index + 1, self.frames_total)
            self._ds = self._reopen()
        except Exception as err:  # any failure here is a write failure for the user
            self._abandon()
            raise _write_error(self.spec, f"saving episode {index}", err, index) from err
        self.next_index = index + 1
        self._frames_in_episode = 0
        return index

    def discard_episode(self) -> None:
        if self._frames_in_episode:
            self._ds.clear_episode_buffer()
        self._frames_in_episode = 0

    def record_session(self, session: dict) -> None:
        append_session(self.root, session)

    def close(self) -> None:
        """Discard unsaved frames and finalize (idempotent)."""
        if self._broken:
            return
        try:
            self.discard_episode()
        finally:
            self._ds.finalize()

    def _abandon(self) -> None:
        """After a write error: stop LeRobot from flushing half an episode later (its ``__del__`` finalizes)."""
        self._broken = True
        writer = getattr(self._ds, "writer", None)
        try:
            if writer is not None:
                writer.cancel_pending_videos()
                writer.close_writer()
        except Exception:  # best effort on a failing disk
            logger.debug("closing the writer after an error failed", exc_info=True)
        for obj in (writer, getattr(self._ds, "meta", None), self._ds):
            if obj is not None:
                for flag in ("_finalized", "_is_finalized"):
                    if hasattr(obj, flag):
                        setattr(obj, flag, True)

"""Incremental replay checkpoints of a benchmark cell.

``save_replay_buffer`` (SB3's convention: one file) pickles every filled row
of every buffer at each call. A cell checkpoints every 25 episodes at the
paper's budget, where the buffers hold the whole run (≈ 3.4 GB at its end), so
compressing all of it again at each checkpoint grows into a noticeable share
of the run. A :class:`ReplayCheckpoint` writes, at each save, only the rows
written since its previous save as one chunk file; a manifest holds the rest of
each buffer's state (position, flags, priorities) and names the chunks that,
applied in order, rebuild the rows. The manifest is written last and
atomically, so a save that is cut short leaves the previous checkpoint whole::

    replay/
        manifest.pkl.gz     the buffers without their rows, and the chunk list
        chunk_000001.pkl.gz rows [lo, hi) of each buffer, as of that save
        chunk_000002.pkl.gz ...
"""

from __future__ import annotations

import gzip
import pickle
import re
import weakref
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hierarchical_agents.benchmark.storage import write_atomically
from hierarchical_agents.buffers import GraphReplayBuffer

MANIFEST = "manifest.pkl.gz"
_CHUNK = re.compile(r"chunk_(\d+)\.pkl\.gz")
_COMPRESSION = 1  # padding rows and the mostly-zero adjacency compress well


class ReplayCheckpoint:
    """Chunked, resumable copy of a model's replay buffers in ``folder``.

    One instance follows one set of buffer objects: a save writes only their
    new rows if the folder holds their earlier rows (saved or loaded by this
    instance), and all filled rows otherwise.

    Args:
        folder: Directory of the manifest and the chunks (created on save).
    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self._held: dict[str, weakref.ref[GraphReplayBuffer]] = {}
        self._chunks: list[str] = []  # the chunks of the held buffers' rows

    def exists(self) -> bool:
        """Whether the folder holds a complete checkpoint."""
        return (self.folder / MANIFEST).exists()

    def save(self, buffers: Mapping[str, GraphReplayBuffer]) -> None:
        """Write the rows of ``buffers`` that the folder lacks, then the manifest."""
        incremental = set(buffers) == set(self._held) and all(
            self._held[name]() is buffer for name, buffer in buffers.items()
        )
        chunks = self._chunks if incremental else []
        ranges = {
            name: buffer.unsaved_rows() if incremental else (0, buffer.filled)
            for name, buffer in buffers.items()
        }
        if all(ranges[name] == (0, b.filled) for name, b in buffers.items()):
            chunks = []  # this chunk rewrites every row: the earlier ones go
        rows = {
            name: (lo, buffers[name].rows(lo, hi))
            for name, (lo, hi) in ranges.items()
            if hi > lo
        }
        if rows:
            name = f"chunk_{self._last_chunk_number() + 1:06d}.pkl.gz"
            write_atomically(self.folder / name, lambda p: _dump(rows, p))
            chunks = [*chunks, name]
        manifest = {
            "buffers": {n: b.without_rows() for n, b in buffers.items()},
            "chunks": chunks,
        }
        write_atomically(self.folder / MANIFEST, lambda p: _dump(manifest, p))
        for path in self.folder.glob("chunk_*.pkl.gz"):
            if path.name not in chunks:
                path.unlink()
        for buffer in buffers.values():
            buffer.mark_saved()
        self._held = {name: weakref.ref(b) for name, b in buffers.items()}
        self._chunks = chunks

    def load(self) -> dict[str, GraphReplayBuffer]:
        """The buffers the folder holds, rows included.

        Raises:
            FileNotFoundError: if the folder holds no checkpoint.
        """
        manifest = _load(self.folder / MANIFEST)
        buffers: dict[str, GraphReplayBuffer] = manifest["buffers"]
        for chunk in manifest["chunks"]:
            for name, (lo, rows) in _load(self.folder / chunk).items():
                buffers[name].write_rows(lo, rows)
        for buffer in buffers.values():
            buffer.mark_saved()
        self._held = {name: weakref.ref(b) for name, b in buffers.items()}
        self._chunks = manifest["chunks"]
        return buffers

    def _last_chunk_number(self) -> int:
        numbers = [
            int(match.group(1))
            for path in self.folder.glob("chunk_*.pkl.gz")
            if (match := _CHUNK.fullmatch(path.name))
        ]
        return max(numbers, default=0)


def _dump(obj: Any, path: Path) -> None:
    with gzip.open(path, "wb", compresslevel=_COMPRESSION) as f:
        pickle.dump(obj, f, protocol=pickle.HIGHEST_PROTOCOL)


def _load(path: Path) -> Any:
    with gzip.open(path, "rb") as f:
        return pickle.load(f)

"""Incremental replay checkpoints rebuild the live buffers exactly."""

from __future__ import annotations

import numpy as np
from conftest import fast_pah_kwargs
from fake_ramp_env import FakeRampEnv

import hierarchical_agents as ha
from hierarchical_agents.benchmark.replay_checkpoint import MANIFEST, ReplayCheckpoint
from hierarchical_agents.buffers import GraphReplayBuffer


def _pah(follow_buffer_size: int = 4000) -> ha.PAH:
    kwargs = fast_pah_kwargs()
    kwargs["lane"]["priority_exponent"] = 0.6  # the L default: a sum tree too
    kwargs["follow"]["buffer_size"] = follow_buffer_size
    return ha.make_algorithm("PAH-MLGAT", FakeRampEnv(), seed=0, **kwargs)


def _assert_same(saved: GraphReplayBuffer, live: GraphReplayBuffer) -> None:
    assert type(saved) is type(live)
    assert (saved.pos, saved.full) == (live.pos, live.full)
    assert saved._arrays == live._arrays
    for name in live._arrays:
        np.testing.assert_array_equal(getattr(saved, name), getattr(live, name))
    if hasattr(live, "priorities"):
        np.testing.assert_array_equal(saved.priorities.tree, live.priorities.tree)
        assert saved.max_priority == live.max_priority


def _chunks(folder) -> list[str]:
    return sorted(p.name for p in folder.glob("chunk_*.pkl.gz"))


def test_saves_after_the_first__write_only_new_rows_and_rebuild_the_buffers(
    tmp_path,
):
    model, checkpoint = _pah(), ReplayCheckpoint(tmp_path)
    model.learn(123, progress_bar=False)  # mid-episode: transitions still open
    checkpoint.save(model.replay_buffer)
    saved_end = {name: b.pos for name, b in model.replay_buffer.items()}
    model.learn(120, progress_bar=False, reset_num_timesteps=False)
    for name, buffer in model.replay_buffer.items():
        lo, hi = buffer.unsaved_rows()
        # The new rows, and the saved row whose transition closed after the save.
        assert 0 < lo < saved_end[name] < hi == buffer.pos
    checkpoint.save(model.replay_buffer)
    assert _chunks(tmp_path) == ["chunk_000001.pkl.gz", "chunk_000002.pkl.gz"]
    assert model.follow_buffer.unsaved_rows() == (0, 0)
    loaded = ReplayCheckpoint(tmp_path).load()
    for name, live in model.replay_buffer.items():
        _assert_same(loaded[name], live)
    # The loaded buffers train on, and the next save adds to the same folder.
    resumed = ha.PAH.load(_saved_model(model, tmp_path), env=FakeRampEnv())
    reader = ReplayCheckpoint(tmp_path)
    resumed.set_replay_buffers(reader.load(), source=str(tmp_path))
    resumed.learn(60, progress_bar=False, reset_num_timesteps=False)
    reader.save(resumed.replay_buffer)
    assert len(_chunks(tmp_path)) == 3
    for name, live in resumed.replay_buffer.items():
        _assert_same(ReplayCheckpoint(tmp_path).load()[name], live)


def _saved_model(model: ha.PAH, folder) -> str:
    path = folder / "model.zip"
    model.save(path)
    return str(path)


def test_a_wrapped_buffer__is_rewritten_whole_and_old_chunks_go(tmp_path):
    model, checkpoint = _pah(follow_buffer_size=150), ReplayCheckpoint(tmp_path)
    model.learn(100, progress_bar=False)
    checkpoint.save(model.replay_buffer)
    model.learn(100, progress_bar=False, reset_num_timesteps=False)
    assert model.follow_buffer.full  # F stores a snapshot per step: wrapped
    assert model.follow_buffer.unsaved_rows() == (0, 150)
    checkpoint.save(model.replay_buffer)
    assert len(_chunks(tmp_path)) == 2  # the L rows are still incremental
    for name, live in model.replay_buffer.items():
        _assert_same(ReplayCheckpoint(tmp_path).load()[name], live)


def test_other_buffers_or_a_cut_short_save__write_every_row_again(tmp_path):
    model = _pah()
    model.learn(120, progress_bar=False)
    ReplayCheckpoint(tmp_path).save(model.replay_buffer)
    (tmp_path / "chunk_000007.pkl.gz").write_bytes(b"from a save cut short")
    other = _pah()
    other.learn(60, progress_bar=False)
    # A new instance does not know what the folder holds: it writes all rows.
    ReplayCheckpoint(tmp_path).save(other.replay_buffer)
    assert _chunks(tmp_path) == ["chunk_000008.pkl.gz"]  # and the stray one goes
    assert (tmp_path / MANIFEST).exists()
    for name, live in other.replay_buffer.items():
        _assert_same(ReplayCheckpoint(tmp_path).load()[name], live)

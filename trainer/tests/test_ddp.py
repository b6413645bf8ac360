"""Data parallel training: two gloo processes under torchrun keep identical replicas."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from _training_data import build_tiny_dataset

from gesticulate_trainer.checkpoint import load_checkpoint

WORKER = Path(__file__).resolve().parent / "_ddp_worker.py"


def _same(a, b, where=""):
    if isinstance(a, torch.Tensor):
        assert torch.equal(a, b), where
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list | tuple):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    else:
        assert a == b, where


def test_two_gloo_processes_stay_identical(tmp_path):
    dataset = build_tiny_dataset(tmp_path)
    run, out = tmp_path / "run", tmp_path / "out"
    out.mkdir()
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--standalone",
        "--nproc_per_node",
        "2",
        str(WORKER),
        str(dataset),
        str(run),
        str(out),
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    if result.returncode != 0 and "gloo" in result.stderr.lower() and "not" in result.stderr:
        pytest.skip(f"gloo unavailable: {result.stderr[-500:]}")
    assert result.returncode == 0, result.stderr[-3000:]
    r0 = torch.load(out / "rank0.pt", weights_only=False)
    r1 = torch.load(out / "rank1.pt", weights_only=False)
    for key in ("initial", "generator", "critic", "opt_generator", "opt_critic", "generator_after"):
        _same(r0[key], r1[key], key)
    # They trained (weights moved) on different data (different losses).
    assert not torch.equal(r0["initial"]["gru1.weight_ih_l0"], r0["generator"]["gru1.weight_ih_l0"])
    assert r0["losses"]["loss_critic"] != r1["losses"]["loss_critic"]
    # Rank 0's checkpoint holds the replicas' weights and both processes' RNG states.
    last = load_checkpoint(run / "last.pt")
    assert last["world_size"] == 2 and len(last["rng"]) == 2
    assert not torch.equal(last["rng"][0]["torch"], last["rng"][1]["torch"])
    _same(last["generator"], r0["generator"], "last.pt")
    assert (run / "best.pt").is_file()

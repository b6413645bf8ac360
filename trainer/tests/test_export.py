"""`gesticulate-train export --random` writes a model the Rust side can check and reproduce."""

import dataclasses
import hashlib
import json

import torch
from safetensors.torch import load_file

from gesticulate_trainer.cli import main
from gesticulate_trainer.export import (
    TINY_CONFIG,
    NormStats,
    Provenance,
    export_generator,
    load_exported,
    random_generator,
)
from gesticulate_trainer.model import Generator


def test_export_random_tiny_round_trips(tmp_path):
    assert main(["export", "--random", "--tiny", "--out", str(tmp_path), "--name", "t"]) == 0
    manifest = json.loads((tmp_path / "t.json").read_text())
    weights_bytes = (tmp_path / "t.safetensors").read_bytes()
    assert manifest["weights_sha256"] == hashlib.sha256(weights_bytes).hexdigest()
    assert manifest["audio"]["feature_names"] == ["power_db", "f0_semitone", "voiced_fraction"]
    assert [j["name"] for j in manifest["motion"]["joints"]][:2] == ["Spine", "Spine1"]
    assert len(manifest["motion"]["joints"]) == 12
    assert manifest["chunk"] == {
        "chunk_frames": 34,
        "seed_frames": 4,
        "hop_frames": 30,
        "overlap": "crossfade",
    }
    assert "overlap" not in manifest["architecture"]
    assert manifest["provenance"]["kind"] == "random-init"

    model, _ = load_exported(tmp_path / "t.json")
    names = set(load_file(str(tmp_path / "t.safetensors")))
    assert names == set(Generator(model.config).state_dict())
    golden = load_file(str(tmp_path / "t.golden.safetensors"))
    assert golden["seed"][0].abs().max() == 0  # the first chunk has no seed
    assert golden["seed"][1, :4].abs().max() > 0 and golden["seed"][1, 4:].abs().max() == 0
    with torch.no_grad():
        again = model(golden["audio"], golden["z"], golden["seed"])
    torch.testing.assert_close(again, golden["output"], rtol=0, atol=1e-6)


def test_export_f16_golden_uses_rounded_weights(tmp_path):
    args = ["export", "--random", "--tiny", "--dtype", "f16", "--out", str(tmp_path)]
    assert main(args) == 0
    weights = load_file(str(tmp_path / "default.safetensors"))
    assert all(t.dtype == torch.float16 for t in weights.values())
    model, manifest = load_exported(tmp_path / "default.json")
    assert manifest["dtype"] == "f16"
    golden = load_file(str(tmp_path / "default.golden.safetensors"))
    with torch.no_grad():
        again = model(golden["audio"], golden["z"], golden["seed"])
    torch.testing.assert_close(again, golden["output"], rtol=0, atol=1e-6)


def test_export_refuses_without_a_source(tmp_path):
    assert main(["export", "--out", str(tmp_path)]) == 2


def test_manifest_hop_follows_the_chunk_layout(tmp_path):
    config = dataclasses.replace(TINY_CONFIG, chunk_frames=24, seed_frames=6, overlap="seed")
    shorter = dataclasses.replace(config, hop_frames=11)
    model = random_generator(config, 0)
    stats = NormStats.placeholder(config.audio_dim, config.pose_dim)
    provenance = Provenance(kind="random-init", note="test")
    paths = export_generator(model, stats, provenance, tmp_path, "c", golden_chunks=2)
    manifest = json.loads(paths["manifest"].read_text())
    assert manifest["chunk"] == {
        "chunk_frames": 24,
        "seed_frames": 6,
        "hop_frames": 18,
        "overlap": "seed",
    }
    assert load_exported(paths["manifest"])[0].config.overlap == "seed"
    # A shorter synthesis hop goes into the manifest's chunk (not the architecture) and back.
    paths = export_generator(random_generator(shorter, 0), stats, provenance, tmp_path, "h")
    manifest = json.loads(paths["manifest"].read_text())
    assert manifest["chunk"]["hop_frames"] == 11 and "hop_frames" not in manifest["architecture"]
    assert load_exported(paths["manifest"])[0].config.hop == 11

"""Writes the synthetic corpus: Takeuchi-layout `gesture<ID>.bvh` + `audio<ID>.wav` pairs.

Layout of the output folder:
- `audio<ID>.wav`: 16 kHz mono speech (see `synth.speech`);
- `gesture<ID>.bvh`: the gesture, on the trainer's Takeuchi skeleton (Hips plus the 12 model
  joints, ZXY channels), at `fps` (20 by default; any rate, so `prepare`'s resampling can be
  exercised on it);
- `gesture<ID>.json`: the labels: the utterance it belongs to, the take, the gesture units with
  family, variant, peaks, apexes and phases (preparation, stroke, hold, retraction) in seconds;
- `corpus.json`: the generator settings, the family probabilities, per-file durations and
  totals (minutes, units per family).

Each utterance (real WAV or espeak-ng) is used for `takes` gestures: the same speech with
different, independently drawn gestures, which is what lets an evaluation measure whether a
model covers the modes of the gesture distribution. Randomness is keyed by (seed, utterance,
take), so a corpus is reproduced exactly by its seed.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from gesticulate_trainer import bvh
from gesticulate_trainer.features import model_features
from gesticulate_trainer.synth import gestures, poses, speech

GENERATOR_VERSION = 1


@dataclass
class CorpusConfig:
    """What to generate: size in minutes of motion, seed, motion frame rate, takes per utterance,
    folders of real speech to include, and whether to synthesise speech with espeak-ng."""

    minutes: float = 60.0
    seed: int = 0
    fps: float = 20.0
    takes: int = 2
    speech_dirs: list[Path] = field(default_factory=list)
    espeak: bool = True


@dataclass
class CorpusSummary:
    files: int
    utterances: int
    minutes: float
    units_per_family: dict[str, int]


def _real_wavs(dirs: list[Path]) -> list[Path]:
    out: list[Path] = []
    for folder in dirs:
        if not folder.is_dir():
            raise speech.SpeechError(f"{folder}: not a folder of WAV files")
        found = sorted(folder.glob("*.wav"))
        if not found:
            raise speech.SpeechError(f"{folder}: no .wav files in it")
        out.extend(found)
    return out


def write_take(out_dir: Path, file_id: str, motion: gestures.SynthMotion, meta: dict) -> dict:
    """Writes gesture<ID>.bvh and gesture<ID>.json; returns the JSON content."""
    clip = bvh.model_motion_to_bvh(motion.rotvecs, 1.0 / motion.fps)
    bvh.write_bvh(out_dir / f"gesture{file_id}.bvh", clip)
    labels = {
        **meta,
        "fps": motion.fps,
        "frames": len(motion.rotvecs),
        "expressivity": round(motion.expressivity, 4),
        "family_names": list(gestures.FAMILIES),
        "units": [u.to_json() for u in motion.units],
    }
    (out_dir / f"gesture{file_id}.json").write_text(json.dumps(labels, indent=1))
    return labels


def build_corpus(out_dir: Path, config: CorpusConfig, progress: bool = True) -> CorpusSummary:
    """Generates the corpus into `out_dir` (created; must not already hold a corpus)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    if any(out_dir.glob("gesture*.bvh")) or (out_dir / "corpus.json").exists():
        raise FileExistsError(f"{out_dir}: already holds a corpus; choose an empty folder")
    if config.takes < 1:
        raise ValueError("takes must be at least 1")
    real = _real_wavs(config.speech_dirs)
    if not config.espeak and not real:
        raise speech.SpeechError("no speech: give --speech folders or allow espeak-ng")
    if config.espeak and not speech.espeak_available():
        raise speech.SpeechError("espeak-ng is not installed (apt-get install espeak-ng)")
    target_s = config.minutes * 60.0
    total_s = 0.0
    files: list[dict] = []
    families: Counter[str] = Counter()
    bar = tqdm(total=round(target_s), unit="s", desc="synth-corpus", disable=not progress)
    utterance = 0
    while total_s < target_s:
        utt_rng = np.random.default_rng([config.seed, utterance, 0])
        if utterance < len(real):
            utt = speech.from_wav(real[utterance], utt_rng)
        elif config.espeak:
            utt = speech.synthesise(utt_rng)
        else:
            break  # real speech used up and no synthesis allowed
        utt_id = f"utt{utterance:05d}"
        first_wav = None
        for take in range(config.takes):
            file_id = f"{len(files) + 1:05d}"
            wav = out_dir / f"audio{file_id}.wav"
            speech.write_wav(wav, utt.samples)
            if first_wav is None:
                first_wav = wav
                features = model_features(wav)
            rng = np.random.default_rng([config.seed, utterance, take + 1])
            motion = gestures.generate(features, rng, fps=config.fps)
            meta = {
                "utterance": utt_id,
                "take": take,
                "seed": [config.seed, utterance, take + 1],
                "speech": {"source": utt.source, **utt.description},
                "duration_s": round(utt.duration_s, 4),
            }
            write_take(out_dir, file_id, motion, meta)
            families.update(u.family for u in motion.units)
            files.append(
                {
                    "id": file_id,
                    "utterance": utt_id,
                    "take": take,
                    "duration_s": round(utt.duration_s, 4),
                }
            )
            total_s += utt.duration_s
            bar.update(round(utt.duration_s))
            if total_s >= target_s:
                break
        utterance += 1
    bar.close()
    summary = CorpusSummary(
        files=len(files),
        utterances=utterance,
        minutes=round(total_s / 60.0, 3),
        units_per_family={f: families.get(f, 0) for f in gestures.FAMILIES[1:]},
    )
    manifest = {
        "generator": "gesticulate synthetic gesture corpus",
        "generator_version": GENERATOR_VERSION,
        "espeak_ng": speech.espeak_version() if config.espeak else "",
        "config": {**asdict(config), "speech_dirs": [str(p) for p in config.speech_dirs]},
        "fps": config.fps,
        "family_names": list(gestures.FAMILIES),
        "family_probabilities": gestures.FAMILY_PROBABILITIES,
        "family_persistence": gestures.FAMILY_PERSISTENCE,
        "p_long_hold": gestures.P_LONG_HOLD,
        "pose_parameters": list(poses.PARAM_NAMES),
        "summary": asdict(summary),
        "files": files,
    }
    (out_dir / "corpus.json").write_text(json.dumps(manifest, indent=1))
    return summary

"""Shared test data: the check for the corpus tools (the Rust feature extractor, espeak-ng) and a
tiny prepared dataset for the training and evaluation tests: two minutes of the synthetic corpus
(espeak-ng speech, procedural gestures, two takes per utterance) through `prepare`."""

from pathlib import Path

import pytest

from gesticulate_trainer.config import Config, load_config
from gesticulate_trainer.features import FeatureExtractionError, find_gesticulate_binary
from gesticulate_trainer.prepare import prepare
from gesticulate_trainer.synth import speech
from gesticulate_trainer.synth.corpus import CorpusConfig, build_corpus

TINY_CONFIG = Path(__file__).resolve().parents[1] / "configs" / "tiny.toml"


def need_corpus_tools(espeak: bool = True) -> None:
    """Skips the calling test unless the Rust `gesticulate` program (the only feature
    extractor) and, with `espeak`, espeak-ng (synthesised speech) are available."""
    try:
        find_gesticulate_binary()
    except FeatureExtractionError as error:
        pytest.skip(str(error))
    if espeak and not speech.espeak_available():
        pytest.skip("espeak-ng is not installed")


def build_tiny_dataset(root: Path, minutes: float = 2.0) -> Path:
    """Builds (or skips the test when the tools are missing) and returns the dataset folder."""
    need_corpus_tools()
    corpus, out = root / "corpus", root / "dataset"
    build_corpus(corpus, CorpusConfig(minutes=minutes, seed=3, takes=2), progress=False)
    prepare(corpus, out, dev_fraction=0.2, test_fraction=0.2, progress=False)
    return out


def tiny_config(dataset: Path, *overrides: str) -> Config:
    return load_config(TINY_CONFIG, [f'data.dataset="{dataset}"', *overrides])

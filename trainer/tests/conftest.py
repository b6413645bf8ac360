"""Set-up shared by the trainer's tests: the project's shared test assets, and one torch thread
for the tests that train or evaluate.

Shared assets (speech, motion capture) live outside the repository, in `../shared/data` next to
it or under `GESTICULATE_DATA_DIR`. A test that needs one is skipped when it is absent, unless
`GESTICULATE_REQUIRE_DATA=1` (as `scripts/test.sh` sets): then it fails, so a run without the
data cannot pass by skipping every test that reads it.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import torch

from gesticulate_trainer.features import REPO_ROOT


def shared_data_dir() -> Path:
    """`GESTICULATE_DATA_DIR`, else `../shared/data` next to the repository."""
    configured = os.environ.get("GESTICULATE_DATA_DIR")
    return Path(configured) if configured else REPO_ROOT.parent / "shared" / "data"


def data_required() -> bool:
    return os.environ.get("GESTICULATE_REQUIRE_DATA") == "1"


def find_shared_asset(relative: str) -> Path:
    """The shared asset `relative` (a file or a folder, e.g. "motion/cmu_pirouette.bvh");
    skips the calling test when it is absent, or fails it under GESTICULATE_REQUIRE_DATA=1."""
    path = shared_data_dir() / relative
    if path.exists():
        return path
    message = f"shared test asset {relative} is absent (looked in {shared_data_dir()})"
    if data_required():
        pytest.fail(f"GESTICULATE_REQUIRE_DATA=1 but {message}")
    pytest.skip(message)


@pytest.fixture(scope="session")
def shared_asset() -> Callable[[str], Path]:
    """`shared_asset("speech/x.wav")`: see `find_shared_asset`."""
    return find_shared_asset


@pytest.fixture(scope="module")
def one_thread() -> Iterator[None]:
    """torch on one thread for the module: training and evaluation figures then do not depend
    on the machine's core count, and two test processes do not fight over the cores."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)

"""The gesture-family classifier used to measure mode coverage."""

import numpy as np
import pytest
from _training_data import need_corpus_tools

from gesticulate_trainer import dataset, gesture_modes
from gesticulate_trainer.prepare import prepare
from gesticulate_trainer.synth import poses
from gesticulate_trainer.synth.corpus import CorpusConfig, build_corpus


@pytest.fixture(scope="module")
def splits(tmp_path_factory):
    need_corpus_tools()
    corpus = tmp_path_factory.mktemp("corpus")
    build_corpus(corpus, CorpusConfig(minutes=6.0, seed=21, takes=2), progress=False)
    out = tmp_path_factory.mktemp("dataset")
    prepare(corpus, out, dev_fraction=0.0, test_fraction=0.25, progress=False)
    return dataset.load_split(out, "train"), dataset.load_split(out, "test")


def test_families_are_told_apart_on_unseen_files(splits, tmp_path):
    train, test = splits
    classifier = gesture_modes.fit_on_split(train)
    features, labels = gesture_modes.split_windows(test)
    known = labels >= 0
    predicted = classifier.predict(features)
    accuracy = float(np.mean(predicted[known] == labels[known]))
    assert accuracy > 0.75, accuracy
    # Every class is recognised on its own windows more often than chance (1 in 6).
    for c in range(len(gesture_modes.CLASSES)):
        mine = known & (labels == c)
        if mine.sum() >= 10:
            assert np.mean(predicted[mine] == c) > 0.4, gesture_modes.CLASSES[c]
    path = tmp_path / "modes.json"
    classifier.save(path)
    again = gesture_modes.ModeClassifier.load(path)
    np.testing.assert_array_equal(again.predict(features), predicted)


def test_histogram_of_the_truth_matches_its_labels(splits):
    train, test = splits
    classifier = gesture_modes.fit_on_split(train)
    motions = [test.file(i)[1] for i in range(len(test.file_ids))]
    shares = gesture_modes.mode_histogram(classifier, motions)
    _, labels = gesture_modes.split_windows(test)
    labels = labels[labels >= 0]
    truth = np.bincount(labels, minlength=len(gesture_modes.CLASSES)) / len(labels)
    assert sum(shares.values()) == pytest.approx(1.0)
    distance = 0.5 * np.abs(np.array(list(shares.values())) - truth).sum()
    assert distance < 0.2


def test_motion_at_rest_is_no_gesture(splits):
    train, _ = splits
    classifier = gesture_modes.fit_on_split(train)
    rest = np.tile(poses.params_to_rotvecs(poses.rest_params()), (200, 1, 1))
    shares = gesture_modes.mode_histogram(classifier, [rest.reshape(200, 36)])
    assert shares["none"] > 0.9

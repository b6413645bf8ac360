"""The training configuration: defaults file, overrides, errors, and the saved form."""

import pytest

from gesticulate_trainer.config import (
    DEFAULT_CONFIG_PATH,
    Config,
    ConfigError,
    load_config,
    to_toml,
)
from gesticulate_trainer.model import Critic, CriticConfig, Generator, GeneratorConfig


def test_default_file_spells_out_every_default():
    assert load_config(DEFAULT_CONFIG_PATH) == Config()
    text = DEFAULT_CONFIG_PATH.read_text()
    for section, values in Config().to_dict().items():
        assert f"[{section}]" in text
        for name in values:
            assert f"\n{name} = " in text, f"{section}.{name} missing from default.toml"


def test_default_architecture_is_the_papers():
    config = Config()
    assert config.generator_config() == GeneratorConfig()
    assert config.critic_config() == CriticConfig()
    two = load_config(None, ['data.features=["power_db", "f0_semitone"]'])
    assert Generator(two.generator_config()).audio_net[0].in_features == 2
    assert Critic(two.critic_config()).audio_net[0].in_features == 2


def test_every_generator_hyper_parameter_is_a_model_key_that_reaches_the_generator():
    from dataclasses import fields

    from gesticulate_trainer.config import GENERATOR_FIELDS_FROM_DATA
    from gesticulate_trainer.model import OVERLAPS

    for f in fields(GeneratorConfig):
        if f.name in GENERATOR_FIELDS_FROM_DATA:
            continue
        if isinstance(f.default, str):
            bumped = next(v for v in OVERLAPS if v != f.default)
        else:
            bumped = f.default + (0.1 if isinstance(f.default, float) else 1)
        config = load_config(None, [f"model.{f.name}={bumped}"])
        assert getattr(config.generator_config(), f.name) == bumped, f.name


def test_overrides_are_typed():
    c = load_config(
        None,
        [
            "train.lr_generator=5e-5",
            "train.steps=7",
            "train.max_minutes=2",  # an integer where a float is expected is fine
            "train.objective=mse",  # a bare word is a string
            "model.critic_channels=[8, 8, 8, 8, 8, 16]",
        ],
    )
    assert c.train.lr_generator == 5e-5 and c.train.steps == 7
    assert c.train.max_minutes == 2.0 and isinstance(c.train.max_minutes, float)
    assert c.train.objective == "mse"
    assert c.critic_config().convs[-1][:2] == (8, 16)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("train.stepz=3", "unknown key 'train.stepz'"),
        ("trian.steps=3", "unknown section 'trian'"),
        ("train.steps=1.5", "train.steps must be an integer"),
        ("train.objective=gan", "train.objective must be one of"),
        ("train.gp_alpha=pixel", "train.gp_alpha must be one of"),
        ("model.overlap=blend", "model.overlap must be one of"),
        ("model.hop_frames=31", "model.hop_frames must be 0"),
        ("train.augment_noise_floor_db=-90", "train.augment_noise_floor_db must be 0"),
        ("train.augment_f0_spread=0.5", "train.augment_f0_spread must be 1"),
        ("train.speed_tail_quantile=1.0", "train.speed_tail_quantile must be within"),
        ('data.features=["f0_semitone"]', "data.features must be a prefix"),
        ("train.steps", "expected section.key=value"),
        ("model.critic_channels=[1, 2]", "model.critic_channels must be 6"),
    ],
)
def test_bad_overrides_name_the_key(override, message):
    with pytest.raises(ConfigError, match=message):
        load_config(None, [override])


def test_bad_file_is_named(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[train]\nsteps = = 3\n")
    with pytest.raises(ConfigError, match="bad.toml: not valid TOML"):
        load_config(bad)
    bad.write_text("[train]\nwarmup = 3\n")
    with pytest.raises(ConfigError, match="bad.toml: unknown key 'train.warmup'"):
        load_config(bad)
    with pytest.raises(ConfigError, match="missing.toml: cannot read"):
        load_config(tmp_path / "missing.toml")


def test_saved_form_reads_back_identically(tmp_path):
    c = load_config(None, ["train.lr_critic=3e-05", 'data.dataset="a \\"quoted\\" path"'])
    path = tmp_path / "config.toml"
    path.write_text(to_toml(c, "header line"))
    assert path.read_text().startswith("# header line\n")
    assert load_config(path) == c

"""Speech for the synthetic corpus: real WAV files and utterances synthesised with espeak-ng.

An espeak-ng utterance is 2-5 sentences from `SENTENCES`, read by a random English voice at a
random rate (130-200 words a minute), pitch (25-75) and volume, written as SSML with 0-2
emphasised words per sentence and pauses between sentences: short (0.25-0.6 s, 50%), medium
(0.8-1.5 s, 30%) or long enough for the speaker to rest (2-3.5 s, 20%). Every utterance, real or
synthetic, is padded with 0.5-2.5 s of silence at both ends and gets a little white noise (-72
to -50 dBFS), so silence looks like a real room to the feature extractor. Output WAVs are
16 kHz mono 16-bit.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np
from scipy.io import wavfile
from scipy.signal import resample_poly

SAMPLE_RATE_HZ = 16_000

VOICES: tuple[str, ...] = (
    "en-us",
    "en-gb",
    "en-gb-scotland",
    "en-gb-x-rp",
    "en-029",
    "en-us+f2",
    "en-us+f3",
    "en-gb+f4",
    "en-us+m3",
    "en-gb+m5",
    "en-us+klatt",
    "en-gb+f5",
)

SENTENCES: tuple[str, ...] = (
    "I want to tell you about something that happened to me last week.",
    "We walked all the way down to the river, and the water was freezing.",
    "Honestly, I have never seen anything like it in my whole life.",
    "The first thing you need to understand is that nobody planned this.",
    "There were three of them, and each one had a different idea.",
    "If you look at the numbers, the answer is actually quite simple.",
    "She opened the door, looked around, and closed it again without a word.",
    "So what do we do now? We start again, from the very beginning.",
    "It was a long time ago, but I still remember the smell of the bakery.",
    "On the left there is a small garden, and on the right a tall old tree.",
    "This is the most important part, so please listen carefully.",
    "He said it would take a week. It took almost a year.",
    "Imagine a huge room, full of people, and everybody is talking at once.",
    "We tried everything, but nothing seemed to work.",
    "The train was late again, so I decided to walk home.",
    "You can put it over there, next to the window.",
    "Why would anyone build a bridge in the middle of nowhere?",
    "At first it looked easy. Then the real problems started.",
    "My grandmother used to say that patience is a kind of courage.",
    "The city changes every year, but the old market is still there.",
    "Let me show you how it works; it is really not that hard.",
    "There is no way we could have known that in advance.",
    "They spent the whole evening arguing about the rules of the game.",
    "First you mix the flour and the water, then you wait for an hour.",
    "I think the real question is not how, but why.",
    "It went up, and up, and up, and then it simply disappeared.",
    "Everybody was waiting for the results, and nobody said a thing.",
    "That was the moment when everything changed for us.",
    "We need more time, more people, and a much better plan.",
    "Look, I am not saying it is wrong. I am saying it is incomplete.",
    "The mountains were covered in snow, even in the middle of summer.",
    "You would not believe how many letters we received.",
    "When the music started, the whole crowd began to dance.",
    "It is a small thing, but it makes a big difference.",
    "Over there, behind the hill, you can see the lights of the village.",
    "The children built a castle out of boxes and old blankets.",
    "I asked him twice, and twice he gave me a different answer.",
    "Think about it: every single day, millions of people do exactly this.",
    "We will meet again on Thursday and decide what to do next.",
    "The storm lasted for three days, and then the sky was perfectly clear.",
    "Some people love it, other people hate it, and I am somewhere in between.",
    "Turn left at the corner, go straight on, and it is the second house.",
    "Nobody knows exactly where the idea came from.",
    "It was bigger than a car, and it was moving very fast.",
    "Can you imagine how difficult that must have been?",
    "In the end, we all agreed that it had been worth it.",
    "The book was on the table, right where I had left it.",
    "One, two, three, and then everybody jumps at the same time.",
)


class SpeechError(RuntimeError):
    """Speech could not be synthesised or read; the message names the file or the tool."""


@dataclass(frozen=True)
class Utterance:
    """A speech recording for the corpus: samples at SAMPLE_RATE_HZ and where it came from."""

    samples: np.ndarray  # float32 in [-1, 1]
    source: str  # "espeak-ng" or the WAV path
    description: dict

    @property
    def duration_s(self) -> float:
        return len(self.samples) / SAMPLE_RATE_HZ


def read_wav_mono(path: Path) -> np.ndarray:
    """A WAV file as float32 mono at SAMPLE_RATE_HZ."""
    try:
        rate_hz, data = wavfile.read(path)
    except (OSError, ValueError) as error:
        raise SpeechError(f"{path}: cannot read as WAV: {error}") from None
    if data.dtype.kind == "i":
        data = data.astype(np.float32) / float(np.iinfo(data.dtype).max)
    elif data.dtype.kind == "u":
        data = (data.astype(np.float32) - 128.0) / 128.0
    data = np.asarray(data, dtype=np.float32)
    if data.ndim == 2:
        data = data.mean(axis=1)
    if rate_hz != SAMPLE_RATE_HZ:
        g = np.gcd(int(rate_hz), SAMPLE_RATE_HZ)
        data = resample_poly(data, SAMPLE_RATE_HZ // g, int(rate_hz) // g).astype(np.float32)
    return data


def write_wav(path: Path, samples: np.ndarray) -> None:
    pcm = np.clip(np.round(samples * 32767.0), -32768, 32767).astype(np.int16)
    wavfile.write(path, SAMPLE_RATE_HZ, pcm)


def pad_and_noise(samples: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Silence of 0.5-2.5 s at both ends and a faint noise floor (-72 to -50 dBFS)."""
    lead = np.zeros(int(rng.uniform(0.5, 2.5) * SAMPLE_RATE_HZ), dtype=np.float32)
    tail = np.zeros(int(rng.uniform(0.5, 2.5) * SAMPLE_RATE_HZ), dtype=np.float32)
    out = np.concatenate([lead, samples, tail])
    noise_dbfs = rng.uniform(-72.0, -50.0)
    out = out + rng.normal(0.0, 10 ** (noise_dbfs / 20.0), size=out.shape).astype(np.float32)
    return np.clip(out, -1.0, 1.0)


def espeak_available() -> bool:
    return shutil.which("espeak-ng") is not None


def espeak_version() -> str:
    """The `espeak-ng --version` line ("" when absent): synthesised audio depends on it."""
    if not espeak_available():
        return ""
    result = subprocess.run(["espeak-ng", "--version"], capture_output=True, text=True, check=False)
    return result.stdout.strip()


def _ssml(sentences: list[str], rng: np.random.Generator) -> tuple[str, list[float]]:
    parts = []
    pauses_s = []
    for i, sentence in enumerate(sentences):
        words = sentence.split()
        for k in rng.choice(len(words), size=int(rng.integers(0, 3)), replace=False):
            words[k] = f"\u0001{words[k]}\u0002"
        text = escape(" ".join(words))
        text = text.replace("\u0001", '<emphasis level="strong">').replace("\u0002", "</emphasis>")
        parts.append(text)
        if i + 1 < len(sentences):
            kind = rng.choice(3, p=[0.5, 0.3, 0.2])
            pause_s = float(rng.uniform(*((0.25, 0.6), (0.8, 1.5), (2.0, 3.5))[kind]))
            pauses_s.append(round(pause_s, 3))
            parts.append(f'<break time="{int(pause_s * 1000)}ms"/>')
    return "<speak>" + " ".join(parts) + "</speak>", pauses_s


def synthesise(rng: np.random.Generator) -> Utterance:
    """A random espeak-ng utterance (see the module docstring), padded and with a noise floor."""
    count = int(rng.integers(2, 6))
    sentences = [SENTENCES[i] for i in rng.choice(len(SENTENCES), size=count, replace=False)]
    ssml, pauses_s = _ssml(sentences, rng)
    voice = str(VOICES[int(rng.integers(len(VOICES)))])
    rate_wpm = int(rng.integers(130, 201))
    pitch = int(rng.integers(25, 76))
    amplitude = int(rng.integers(80, 181))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "utt.wav"
        cmd = ["espeak-ng", "-m", "-v", voice, "-s", str(rate_wpm), "-p", str(pitch)]
        cmd += ["-a", str(amplitude), "-w", str(out), ssml]
        try:
            result = subprocess.run(cmd, capture_output=True, text=True, check=False)
        except FileNotFoundError:
            raise SpeechError("espeak-ng is not installed (apt-get install espeak-ng)") from None
        if result.returncode != 0 or not out.is_file():
            raise SpeechError(f"espeak-ng failed for voice {voice}: {result.stderr.strip()}")
        samples = read_wav_mono(out)
    return Utterance(
        samples=pad_and_noise(samples, rng),
        source="espeak-ng",
        description={
            "voice": voice,
            "rate_wpm": rate_wpm,
            "pitch": pitch,
            "amplitude": amplitude,
            "sentences": sentences,
            "pauses_s": pauses_s,
            "ssml": ssml,
        },
    )


def from_wav(path: Path, rng: np.random.Generator) -> Utterance:
    """A real recording, padded with silence and given the same noise floor treatment."""
    return Utterance(pad_and_noise(read_wav_mono(path), rng), str(path), {"file": path.name})

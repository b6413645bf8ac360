"""Times Praat's pitch + intensity (parselmouth) on a WAV file, for `gesticulate bench features`.

Usage: python -m gesticulate_trainer.bench_praat IN.wav [--repeats N]
Prints one JSON line: {"duration_s": ..., "times_s": [...]}.
"""

from __future__ import annotations

import argparse
import json
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("wav")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    import parselmouth

    sound = parselmouth.Sound(args.wav)
    times = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        sound.to_pitch_ac(time_step=0.01, pitch_floor=75.0, pitch_ceiling=600.0)
        sound.to_intensity(minimum_pitch=75.0, time_step=0.01)
        times.append(time.perf_counter() - start)
    print(json.dumps({"duration_s": sound.duration, "times_s": times}))


if __name__ == "__main__":
    main()

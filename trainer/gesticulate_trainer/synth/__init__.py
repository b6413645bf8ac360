"""The synthetic gesture corpus: speech (real WAVs and espeak-ng) paired with procedural,
prosody-aligned gestures on the Takeuchi skeleton. See `gestures` for the generator's rules and
`corpus` for how files are written."""

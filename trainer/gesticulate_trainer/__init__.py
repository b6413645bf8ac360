"""Gesticulate trainer: prepares data, trains the speech-to-gesture WGAN and exports weights."""

__version__ = "0.1.0"

"""Policies shown: playback at chosen commands, style showcases beside their clips, figures of runs and tables."""

"""Distillation into a student: the methods, discriminators, style data and posture, the online teacher stream."""

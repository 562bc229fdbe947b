"""Transcription: the contact-implicit NLP of one half step (constraints, energy cost)."""

from .constraints import CONTACT_NAMES, clearance
from .energy import eta_blend, eta_sharp, gait_energy, motor_power
from .problem import Transcription, build_transcription

__all__ = ["CONTACT_NAMES", "Transcription", "build_transcription", "clearance", "eta_blend", "eta_sharp", "gait_energy", "motor_power"]

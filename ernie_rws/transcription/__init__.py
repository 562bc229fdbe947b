"""Transcription: the gait problem as an NLP, in one of two forms behind one interface.

- :mod:`~ernie_rws.transcription.base`: the :class:`NLP` base class every form derives from (layout,
  bounds, constraint groups, parameters, seeds in and results out), and the terms they share;
- :mod:`~ernie_rws.transcription.contact_implicit`: the paper's (Posa-style, complementarity relaxed);
- :mod:`~ernie_rws.transcription.hybrid`: the physically consistent one (collocated single support, a
  rigid impact);
- their parts: :mod:`~ernie_rws.transcription.constraints` (one function per equation),
  :mod:`~ernie_rws.transcription.energy` (eqs. 12-14), :mod:`~ernie_rws.transcription.assembly` (the
  derivatives), :mod:`~ernie_rws.transcription.seeds` (initial guesses).

:data:`REGISTRY` maps a :class:`~ernie_rws.config.TranscriptionKind` to its class; :func:`transcription_class`
is the one place where a configuration's transcription is looked up.
"""

from ..config import ProblemConfig, TranscriptionKind
from ..dynamics import Dynamics
from ..model import ErnieModel
from .base import NLP
from .constraints import CONTACT_NAMES, clearance
from .contact_implicit import ContactImplicitTranscription
from .energy import eta_blend, eta_sharp, gait_energy, motor_power
from .hybrid import HybridTranscription

Transcription = ContactImplicitTranscription  # the paper's, the default

REGISTRY: dict[TranscriptionKind, type[NLP]] = {
    TranscriptionKind.CONTACT_IMPLICIT: ContactImplicitTranscription,
    TranscriptionKind.HYBRID: HybridTranscription,
}


def transcription_class(config: ProblemConfig) -> type[NLP]:
    """The class of ``config``'s transcription (``config.transcription`` is validated by the configuration)."""
    return REGISTRY[TranscriptionKind(config.transcription)]


def build_transcription(config: ProblemConfig, robot: ErnieModel, dyn: Dynamics) -> NLP:
    """The NLP of ``config`` in its own transcription, after that transcription's checks of the configuration."""
    cls = transcription_class(config)
    cls.check(config)
    return cls.build(config, robot, dyn)


__all__ = ["CONTACT_NAMES", "NLP", "REGISTRY", "ContactImplicitTranscription", "HybridTranscription", "Transcription",
           "TranscriptionKind", "build_transcription", "clearance", "eta_blend", "eta_sharp", "gait_energy", "motor_power",
           "transcription_class"]

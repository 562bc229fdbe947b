"""A solver's transcription kept on disk beside its compiled library, and restored without building the graph.

The key of a transcription (:func:`numeric_key`) is its structure (:func:`structure_key`), the robot's
URDF, the dynamics backend, the package's source hash and the CasADi and Pinocchio versions; beside the
library (:mod:`ernie_rws.codegen`) the cache keeps the transcription's bounds, constraint groups, layout and
numeric functions (``transcription_<key>.npz``).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import zipfile

import casadi as ca
import numpy as np
import pinocchio

from .. import codegen, version
from ..config import ProblemConfig
from ..dynamics import available_backends
from ..files import cache_dir
from ..model import ErnieModel
from ..transcription import NLP
from ..transcription.base import mode_of


def structure_key(config: ProblemConfig) -> tuple:
    """What fixes the NLP's structure: everything but eps and the fixed speed / step length value."""
    d = config.to_dict()
    for k in ("speed", "step_length", "complementarity_tol"):
        d.pop(k)
    d["mode"] = mode_of(config)
    return tuple(sorted((k, repr(v)) for k, v in d.items()))


def numeric_key(config: ProblemConfig, robot: ErnieModel, backend: str | None = None) -> str:
    """What fixes a transcription without building it: the structure, the robot's URDF, the dynamics
    backend, the package's source (:data:`~ernie_rws.version.SOURCE_HASH`) and the CasADi and Pinocchio
    versions; hashed."""
    text = "|".join([repr(structure_key(config)), robot.description.text, backend or available_backends()[0],
                     version.SOURCE_HASH, ca.__version__, pinocchio.__version__])
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _numeric_path(key: str):
    return cache_dir() / f"transcription_{key}.npz"


def store_numeric(key: str, tr: NLP) -> None:
    """Keep the transcription ``tr`` without its graph (:meth:`~ernie_rws.transcription.base.NLP.numeric_state`)
    and its library's key in the cache, for :func:`restore_numeric` (an atomic write)."""
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".transcription-", suffix=".npz")
    with os.fdopen(fd, "wb") as fh:
        np.savez(fh, library=np.array(codegen.library_key(tr.nlp)), **tr.numeric_state())
    os.replace(tmp, _numeric_path(key))


def restore_numeric(key: str, config: ProblemConfig, robot: ErnieModel, kind: type[NLP]) -> tuple[NLP, str] | None:
    """The transcription (a ``kind``) of ``key`` without its graph and its compiled library's path, if the
    cache holds both (else None: the caller builds the graph)."""
    try:
        with np.load(_numeric_path(key), allow_pickle=False) as state:
            library = codegen.library_path(str(state["library"]))
            if not library.exists():
                return None
            g = ca.external("nlp_g", str(library))
            return kind.from_numeric_state(config, robot, state, g), str(library)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile):  # absent, or half written by a killed process
        return None


def transcription_and_library(config: ProblemConfig, robot: ErnieModel, build, kind: type[NLP], compiled: bool, wait: bool,
                              backend: str | None = None) -> tuple[NLP, str | None, object]:
    """``config``'s transcription (a ``kind``), its compiled library and the library's background compilation.

    ``compiled``: restored without its graph where the cache holds it with its library
    (:func:`restore_numeric`); else built by ``build()``, its library taken from the cache, compiled here
    (``wait``) or in a background process, and the transcription stored for the next process. Otherwise
    built, for the virtual machine (no library)."""
    if not compiled:
        return build(), None, None
    key = numeric_key(config, robot, backend)
    restored = restore_numeric(key, config, robot, kind)
    if restored is not None:
        return (*restored, None)
    tr = build()
    library = codegen.compiled_library(tr.nlp) if wait else codegen.cached_library(tr.nlp)
    compiling = codegen.compile_in_background(tr.nlp) if library is None else None
    store_numeric(key, tr)
    return tr, library, compiling

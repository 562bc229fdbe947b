"""ernie-rws: what does a reaction wheel do to the energy cost of walking?

Pipeline: robot (URDF) -> model (Pinocchio) -> dynamics (CasADi) -> transcription -> solve ->
result -> studies -> playback.
"""

from .config import ProblemConfig
from .errors import ConfigError, ErnieError, GaitFileError, RobotDescriptionError, SolveError
from .model import ErnieModel, build_model
from .result import GaitResult, load_gait, save_gait
from .robot import robot_description, robot_urdf
from .version import __version__ as __version__

__all__ = [
    "ConfigError", "ErnieError", "ErnieModel", "GaitFileError", "GaitResult", "ProblemConfig", "RobotDescriptionError",
    "SolveError", "build_model", "load_gait", "robot_description", "robot_urdf", "save_gait",
]

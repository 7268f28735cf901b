"""graspclip: task-oriented grasp prediction from an RGB image and a language instruction."""

from .grasp import Grasp

__version__ = "0.1.0"
__all__ = ["Grasp", "GraspCLIP", "__version__"]


def __getattr__(name: str):
    # The model pulls in torch; keep `import graspclip` light for geometry-only users.
    if name == "GraspCLIP":
        from .models.graspclip import GraspCLIP

        return GraspCLIP
    raise AttributeError(f"module 'graspclip' has no attribute {name!r}")

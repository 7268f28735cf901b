"""graspclip.models: frozen encoders, Task-Oriented Fusion (COG, FAG), decoder, and ``GraspCLIP``."""

from .config import PRESETS, ModelConfig
from .encoders import FrozenEncoder, create_encoder, list_encoders, register_encoder
from .features import TextFeatures, VisualFeatures
from .graspclip import GraspCLIP, ImageEncoding

__all__ = ["GraspCLIP", "ImageEncoding", "ModelConfig", "PRESETS", "FrozenEncoder", "create_encoder",
           "list_encoders", "register_encoder", "TextFeatures", "VisualFeatures"]

"""graspclip.models: frozen encoders (offline, clip-rn50, random) behind one interface."""

from .encoders import FrozenEncoder, create_encoder, list_encoders, register_encoder
from .features import TextFeatures, VisualFeatures

__all__ = ["FrozenEncoder", "create_encoder", "list_encoders", "register_encoder", "TextFeatures", "VisualFeatures"]

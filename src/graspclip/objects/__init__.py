"""graspclip.objects: the procedural library of 3D tool models with part labels and annotated grasps.

>>> from graspclip.objects import library, get_instance
>>> inst = get_instance("knife_00")
>>> assets_xml, body_xml = inst.mjcf("obj0")
"""

from .categories import CATEGORY_PARTS, INSTANCE_COUNTS, UPRIGHT_CATEGORIES
from .instances import get_instance, instances_of, library
from .mjcf import parse_geom_name
from .model import GRIPPER_STROKE, JAW_SIZE, ObjectGrasp, ToolInstance, opening_for

__all__ = ["CATEGORY_PARTS", "INSTANCE_COUNTS", "UPRIGHT_CATEGORIES", "GRIPPER_STROKE", "JAW_SIZE",
           "ObjectGrasp", "ToolInstance", "library", "get_instance", "instances_of", "opening_for",
           "parse_geom_name"]

"""CAD knowledge: reading STEP into a Product, and analysing it into an AssemblyPlan."""

from jigless.cad.analyze import analyze, try_analyze
from jigless.cad.materials import Material
from jigless.cad.plan import AssemblyPlan, AssemblyStep, Joint, JointType
from jigless.cad.product import ConeFeature, CylinderFeature, Mesh, Part, Product
from jigless.cad.step import read_step

__all__ = [
    "AssemblyPlan",
    "AssemblyStep",
    "ConeFeature",
    "CylinderFeature",
    "Joint",
    "JointType",
    "Material",
    "Mesh",
    "Part",
    "Product",
    "analyze",
    "read_step",
    "try_analyze",
]

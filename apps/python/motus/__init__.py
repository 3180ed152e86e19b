"""motus: speech in, body gestures out.

>>> import motus
>>> model = motus.Model()                       # the shipped model
>>> motion = model.render("speech.wav")         # the motion `motus render` makes
>>> motion.rotations.shape                      # (T, 52, 4) quaternions x, y, z, w
>>> motion.to_bvh("speech.bvh"); motion.to_video("speech.mp4", audio="speech.wav")
>>> motus.render_many("manifest.csv", "out/")   # many clips, one model, every core

``motus.ray.render_dataset`` spreads a batch over a Ray cluster. Reference: docs/python.md.
"""
from ._native_loader import native as _native
from .batch import read_manifest, render_item, render_many
from .model import Model, Pose, Stream, complete
from .motion import Motion

__version__: str = _native.version


def bone_names() -> list[str]:
    """The canonical skeleton's bones (Unity HumanBodyBones names), in rotation order."""
    return list(_native.bone_names())


def face_names() -> list[str]:
    """The expression presets of ``Motion.face`` and ``Pose.expressions`` (VRM 0.x names)."""
    return list(_native.face_names())


__all__ = ["Model", "Motion", "Stream", "Pose", "complete", "render_many", "render_item", "read_manifest",
           "bone_names", "face_names", "__version__"]

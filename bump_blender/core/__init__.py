"""The bpy-free core of bump_blender: the extended UFO language, the bump motion engine,
spline maths and the flattened-frame writer. Nothing under this package imports ``bpy``."""

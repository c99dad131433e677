"""File formats: BVH, glTF 2.0 / GLB, static meshes, mapping and scene files."""

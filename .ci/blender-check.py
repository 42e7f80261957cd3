"""Imports a crowd .glb into Blender (bpy, `pip install bpy==4.2.0` on Python 3.11) and prints
what Blender made of it: a manual check (the bpy wheel is too big for CI).
Usage: python .ci/blender-check.py out/crowd/scene.glb"""
import json, sys
import bpy
path = sys.argv[-1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
objs = bpy.context.scene.objects
meshes = [o for o in objs if o.type == "MESH"]
arms = [o for o in objs if o.type == "ARMATURE"]
skinned = [o for o in meshes if any(m.type == "ARMATURE" for m in o.modifiers)]
keyed = [o for o in meshes if o.data.shape_keys and len(o.data.shape_keys.key_blocks) > 1]
actions = list(bpy.data.actions)
frame_range = [a.frame_range[:] for a in actions][:3]
# Evaluate a garment and a body at a later frame to see they move.
sc = bpy.context.scene
def eval_first_vertex(o, frame):
    sc.frame_set(frame)
    dg = bpy.context.evaluated_depsgraph_get()
    e = o.evaluated_get(dg)
    m = e.to_mesh()
    v = (e.matrix_world @ m.vertices[0].co)
    e.to_mesh_clear()
    return list(v)
moves = {}
for o in (skinned[:1] + keyed[:1]):
    a, b = eval_first_vertex(o, 1), eval_first_vertex(o, 40)
    moves[o.name] = sum((x - y) ** 2 for x, y in zip(a, b)) ** 0.5
print(json.dumps({"meshes": len(meshes), "armatures": len(arms), "skinned": len(skinned),
                  "with_shape_keys": len(keyed), "shape_keys_first": len(keyed[0].data.shape_keys.key_blocks) if keyed else 0,
                  "actions": len(actions), "frame_ranges": frame_range, "first_vertex_moves_m": moves}))

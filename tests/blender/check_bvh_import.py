"""Headless check that Blender's BVH importer reproduces handcap's keypoints.

Imports a BVH written by `handcap export-bvh`, evaluates every frame, takes the
posed joint positions (bone heads; fingertips are the last bones' tails),
projects them back to pixels with the pose CSV's scale and the principal point
given to export-bvh, and compares with the CSV's keypoint columns (k0_u ...
k20_v, e.g. a synthetic truth.csv). Optional: not part of CI (Blender is big);

    handcap synth seq --frames 30 --size 640x480
    handcap export-bvh seq/truth.csv --hand seq/hand.json --size 640x480 --out seq/motion.bvh
    blender --background --factory-startup --python tests/blender/check_bvh_import.py -- \
        seq/motion.bvh seq/truth.csv 319.5 239.5

Exit status 0 when every keypoint is within the tolerance (default 0.01 px).
"""
import csv
import sys

import bpy

FINGERS = [("thumb", ["thumb_cmc", "thumb_mcp", "thumb_ip"])] + [
    (f, [f + "_mcp", f + "_pip", f + "_dip"]) for f in ("index", "middle", "ring", "little")
]


def patch_debian_bvh_importer():
    """Debian 12's Blender 3.4 runs on Python 3.11, where open(..., 'rU') is an
    error; its BVH importer still passes 'rU'. Shadow open() in that module."""
    import builtins
    import addon_utils
    addon_utils.enable("io_anim_bvh")
    import io_anim_bvh.import_bvh as importer

    def compatible_open(file, mode="r", *args, **kwargs):
        return builtins.open(file, mode.replace("U", ""), *args, **kwargs)

    importer.open = compatible_open


def main(argv):
    bvh_path, csv_path, cx, cy = argv[0], argv[1], float(argv[2]), float(argv[3])
    tolerance = float(argv[4]) if len(argv) > 4 else 0.01
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))

    bpy.ops.wm.read_factory_settings(use_empty=True)
    patch_debian_bvh_importer()
    # axis_forward='Y', axis_up='Z' is Blender's own frame: no axis conversion,
    # so Blender's world is the BVH world (x right, y up, z toward the viewer).
    bpy.ops.import_anim.bvh(filepath=bvh_path, global_scale=1.0, frame_start=1, use_fps_scale=False,
                            rotate_mode="NATIVE", axis_forward="Y", axis_up="Z")
    armature = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    scene = bpy.context.scene
    worst = 0.0
    worst_where = ""
    for i, row in enumerate(rows):
        scene.frame_set(i + 1)
        bones = armature.pose.bones
        points = {0: armature.matrix_world @ bones["wrist"].head}
        for f, (_, names) in enumerate(FINGERS):
            for k, name in enumerate(names):
                points[1 + 4 * f + k] = armature.matrix_world @ bones[name].head
            points[4 + 4 * f] = armature.matrix_world @ bones[names[2]].tail
        s = float(row["s"])
        for k, p in points.items():
            # World -> camera frame (y down, z forward), then scaled orthography.
            u = s * p.x + cx
            v = s * -p.y + cy
            err = ((u - float(row["k%d_u" % k])) ** 2 + (v - float(row["k%d_v" % k])) ** 2) ** 0.5
            if err > worst:
                worst, worst_where = err, "frame %s keypoint %d" % (row["frame"], k)
    print("BVH import check: %d frames, worst keypoint error %.6f px (%s)" % (len(rows), worst, worst_where))
    return 0 if worst <= tolerance else 1


if __name__ == "__main__":
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(args) < 4:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(args))

# A 3-D film: a fern grows into a tree while the camera walks half way round it.  Both are
# 3-D IFS (y up, standing on y = 0); their morph is connected everywhere on its locus, so the
# path is the straight diagonal.  The trunk maps (thin, squeezed copies) are drawn as bark.
name: tree-3d
description: "3-D: a spiralling fern grows into a tree with three boughs, seen from a camera that turns half way round it"
initial: ifs/fern-3d.yaml
final: ifs/tree-3d.yaml
frames: 96
fps: 24
seed: 4
style: tree
locus: {resolution: 24}
camera: {orbit: 180}

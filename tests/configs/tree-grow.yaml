# Golden case: the tree style, and a morph between different numbers of maps (3 into 4).
name: tree-grow
initial: ../../configs/ifs/sierpinski.yaml
final: ../../configs/ifs/tree.yaml
frames: 9
fps: 8
seed: 4
style: tree
points: {count: 8000}
locus: {resolution: 24}
render: {width: 160, height: 90}
# The references were made by the original planner: maps paired by geometry, the shortest
# route, frames even in (u, v).  These keys keep it, so the references still hold.
correspondence: geometric
path: {route: shortest, pacing: uv}

# Golden case: the generic points style, a 3-map dragon into the Sierpinski triangle.
name: points-dragon
initial: ../../configs/ifs/terdragon.yaml
final: ../../configs/ifs/sierpinski.yaml
frames: 9
fps: 8
seed: 3
style: points
points: {count: 6000}
locus: {resolution: 16}
render: {width: 160, height: 90}
# The references were made by the original planner: maps paired by geometry, the shortest
# route, frames even in (u, v).  These keys keep it, so the references still hold.
correspondence: geometric
path: {route: shortest, pacing: uv}

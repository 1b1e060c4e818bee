# Golden case: a morph into maps with reflections (det < 0).  The final IFS draws the same
# Sierpinski triangle with each map mirrored (x -> 1 - x inside each corner), so every map
# changes orientation: det changes sign once along u, the documented opposite-orientation path.
name: mirror-sierpinski
initial: ../../configs/ifs/levy-c.yaml
final:
  name: sierpinski-mirrored
  source: "the Sierpinski triangle with mirrored maps: 0.5 (1 - x, y) + corner"
  maps:
    - [-0.5, 0.0, 0.0, 0.5, 0.5, 0.0]
    - [-0.5, 0.0, 0.0, 0.5, 1.0, 0.0]
    - [-0.5, 0.0, 0.0, 0.5, 0.75, 0.4330127018922193]
frames: 9
fps: 8
seed: 6
style: points
points: {count: 6000}
locus: {resolution: 16}
render: {width: 160, height: 90}
# The references were made by the original planner: maps paired by geometry, the shortest
# route, frames even in (u, v).  These keys keep it, so the references still hold.
correspondence: geometric
path: {route: shortest, pacing: uv}

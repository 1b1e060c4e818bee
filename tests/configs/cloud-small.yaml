# Golden case: the cloud style (lit volumetric media from a df3 density).
name: cloud-small
initial: ../../configs/ifs/cloud-cumulus.yaml
final: ../../configs/ifs/cloud-stratus.yaml
frames: 9
fps: 8
seed: 11
style: cloud
points: {count: 20000}
locus: {resolution: 16}
render: {width: 160, height: 90}
# The references were made by the original planner: maps paired by geometry, the shortest
# route, frames even in (u, v).  These keys keep it, so the references still hold.
correspondence: geometric
path: {route: shortest, pacing: uv}

# A seamless loop through five classic shapes: each segment keeps the shape connected where a
# route exists, and the last frame steps back into the first like any other.
name: tour
description: "A loop: Sierpinski triangle, Koch curve, Levy dragon, fern, tree, and back"
# In this order every segment has a connected route (others, such as fern to Heighway dragon
# to Koch, have a segment without one).
keyframes:
  - ifs/sierpinski.yaml
  - ifs/koch.yaml
  - ifs/levy-c.yaml
  - ifs/barnsley-fern.yaml
  - ifs/tree.yaml
loop: true
# The library's shapes come in every size (the fern is ten times the triangle): one size for all.
fit: true
frames: 240
fps: 24
seed: 7
style: points
locus: {resolution: 64}

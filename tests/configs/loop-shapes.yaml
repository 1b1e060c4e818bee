# Golden case: a three-keyframe loop in the points style, through keyframes of 3, 4 and 2
# maps, with the correspondence chosen for connectedness, the roomy route and shape pacing.
name: loop-shapes
keyframes:
  - ../../configs/ifs/sierpinski.yaml
  - ../../configs/ifs/koch.yaml
  - ../../configs/ifs/levy-c.yaml
loop: true
frames: 12
fps: 8
seed: 5
style: points
points: {count: 6000}
locus: {resolution: 24}
render: {width: 160, height: 90}

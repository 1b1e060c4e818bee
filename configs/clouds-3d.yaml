# A 3-D film: a cumulus heap towers up into a congestus and settles back, while the camera
# goes once round it; a whole turn, so the loop plays seamlessly on repeat.  Both clouds are
# 3-D IFS on a flat base at y = 0, drawn as lit media from a 3-D density of their points.
name: clouds-3d
description: "3-D: a cumulus heap towers into a congestus and settles back, seen from a camera that goes once round it"
keyframes:
  - ifs/cloud-cumulus-3d.yaml
  - ifs/cloud-congestus-3d.yaml
loop: true
frames: 96
fps: 24
seed: 13
style: cloud
locus: {resolution: 24}
camera: {orbit: 360}

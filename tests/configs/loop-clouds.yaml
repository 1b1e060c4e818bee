# Golden case: the default film's loop of three clouds, small: cloud style, shape pacing.
name: loop-clouds
keyframes:
  - ../../configs/ifs/cloud-cumulus.yaml
  - ../../configs/ifs/cloud-stratus.yaml
  - ../../configs/ifs/cloud-puffs.yaml
loop: true
frames: 12
fps: 8
seed: 11
style: cloud
points: {count: 20000}
locus: {resolution: 16}
render: {width: 160, height: 90}

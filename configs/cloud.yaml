# The default movie: a seamless loop through three clouds.  A heaped cumulus settles into a
# wide, low stratus layer, breaks into round puffs, and billows back into the heap.
name: cloud
description: "A loop: cumulus, stratus, puffs, and back to the cumulus, rendered as scattering media"
keyframes:
  - ifs/cloud-cumulus.yaml
  - ifs/cloud-stratus.yaml
  - ifs/cloud-puffs.yaml
loop: true
frames: 96
fps: 24
seed: 11
style: cloud
locus: {resolution: 48}

# The paper's Figure 4: a cloud animated by changing the maps of its IFS.
name: cloud-drift
description: "Karam et al., Figure 4: round puffs drift and billow into a cumulus heap"
initial: ifs/cloud-puffs.yaml
final: ifs/cloud-cumulus.yaml
frames: 96
fps: 24
seed: 5
style: cloud
locus: {resolution: 48}

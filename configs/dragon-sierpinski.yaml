# The paper's Figure 2: a 3-map dragon (the terdragon) becomes the Sierpinski triangle.
name: dragon-sierpinski
description: "Karam et al., Figure 2: dragon to Sierpinski triangle by polar decomposition"
initial: ifs/terdragon.yaml
final: ifs/sierpinski.yaml
frames: 96
fps: 24
seed: 2
style: points
locus: {resolution: 64}

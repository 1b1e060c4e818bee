# The paper's Figure 3: the Sierpinski triangle grows into a tree (3 maps into 4).
name: sierpinski-tree
description: "Karam et al., Figure 3: Sierpinski triangle to tree"
initial: ifs/sierpinski.yaml
final: ifs/tree.yaml
frames: 96
fps: 24
seed: 4
style: tree
locus: {resolution: 64}

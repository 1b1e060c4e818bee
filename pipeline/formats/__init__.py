"""Files in and out: configs and IFS files (validated at the door), PLY points, images, the
contact sheet, the locus figure, the stage artefacts, atomic writes and the workspace layout.
Imports the mathematical core only."""

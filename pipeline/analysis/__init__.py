"""Stage 4b: what a warp did to the motion, in numbers: foot contacts, foot skate, speeds."""

"""The project's units, below everything that measures in them: the simulator's px in um.

Positions and speeds are px and px/s everywhere (docs/model.md); a px is UM_PER_PX um, the rig's
camera pixel (3.45 um behind a 10x objective: docs/rig.md), so a simulator px is an image px of
the lab's camera. A microscope of another pixel size scales by UM_PER_PX / its px_size.
"""

UM_PER_PX = 0.345  # um per simulator px

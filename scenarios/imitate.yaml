# The mimesis loop of the paper's prior work: a person's motion (a file replayed at real time,
# or the live MMSK stream) is retargeted onto the robot, recognised in the robot's own
# proto-symbol space and the robot performs the recognised motion through the whole-body
# controller. `mimetic run scenarios/imitate.yaml --video out.mp4` shows the person's ghost
# beside the robot. Other person: `--source FILE` (absolute or relative to $MIMETIC_DATA) or
# `--source udp:47800` with `mimetic stream serve FILE --port 47800` in another shell.
name: imitate
description: imitate a Bandai-Namco punch clip (retargeted, recognised, performed)
duration_s: 60.0             # upper bound; a file source ends at its length + tail_s
reference:
  kind: imitate
imitate:
  source: bandai_namco_motion_1/data/dataset-1_punch_normal_001.bvh
  # stream: {port: 47800, connect_s: 10.0}   # instead of source: the live stream
  tail_s: 3.5                # keep running after the clip so the last pattern ends [s]
  hysteresis: 7              # consecutive active windows before a pattern starts
  perform: generated         # or: demonstration (a fresh procedural demonstration)

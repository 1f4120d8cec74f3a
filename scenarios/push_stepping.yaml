# A 2.5 N s forward trunk push on the robot standing in guard, recovered by a step (issue 11):
# the capture point leaves the feet during the push, the step planner picks the swing foot,
# where and when it lands, the support schedule takes the step, the robot stays up.
# `mimetic run scenarios/push_stepping.yaml --video runs/push_step.mp4` (MUJOCO_GL=egl).
name: push_stepping
description: a 2.5 N s forward push recovered by a step
duration_s: 3.0
reference:
  kind: stand
pushes:
  - {time: 1.0, direction: forward, impulse: 2.5, duration: 0.1}

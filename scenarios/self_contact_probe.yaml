# Drives the arms and legs into each other on purpose (mimetic_control.probe): arms crossed in
# front of the trunk, the left heel raised behind the body with the left fist reaching back to
# the sole (a pair only the QP guards and only the all-pairs self-contact metric sees), the left
# knee against the stance knee. With the QP's self-collision avoidance (the default controller)
# no two robot bodies touch; with `self_collision: {enabled: false}` they do
# (tests/test_control_self_contact.py runs both).
name: self_contact_probe
description: limbs driven into each other on purpose; avoidance must keep them apart
duration_s: 11.5
reference:
  kind: probe
expect:
  self_contacts: 0               # the default, stated: the point of the scenario
  single_support_s: {min: 4.0}   # the heel-to-hand and knee probes really ran on one foot

# Your own airframe: a packaged one with only what you change. `extends` names a packaged airframe
# (or a YAML path relative to this file); mappings merge key by key, lists are replaced.
extends: tilt_tri_2dof
name: my_tri
description: paper 000's vehicle flown by the PD controller of controller_template.py
autopilot:
  controller:
    name: controller_template.py:PdController   # the one line that plugs your controller in

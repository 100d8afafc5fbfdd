"""Sizes, masses and nominal places of the kitchen props, in metres and kilograms.

One source for the MJCF generator (assets/make_kitchen.py), the layout and the tasks; where each
number came from is in assets/README.md.
"""

COUNTER = dict(x=(-0.25, 0.70), y=(-0.55, 0.45), thickness=0.04)
SINK = dict(x=(0.0, 0.20), y=(-0.48, -0.22), depth=0.09, wall=0.01)
POT = dict(pos=(0.30, 0.0), radius=0.06, wall=0.006, height=0.07, mass=0.6)
LID = dict(radius=0.067, half_thick=0.004, knob_radius=0.0125, knob_half=0.0125, mass=0.06)
PAN = dict(pos=(0.28, 0.21), radius=0.065, wall=0.006, height=0.03, base=0.004,
           handle=(0.045, 0.011, 0.009), handle_z=0.022)
PLATE = dict(pos=(0.31, -0.21), radius=0.065, half_thick=0.005, mass=0.3)
BALL = dict(pos=(0.42, 0.11), radius=0.02, mass=0.02)
RING_SEGMENTS = 12
PAN_DENSITY = 500  # kg/m^3: a light toy pan, about 80 g in all


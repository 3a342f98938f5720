# Take off, two legs (one rolled 8 degrees, held by the over-actuated airframe), home, land.
# Positions: metres north, east, down from home; angles in degrees.
items:
  - takeoff: 2
  - speed: 1.0
  - waypoint: [2, 0, -2]
  - attitude: [8, 0]
  - waypoint: [2, 2, -2]
  - attitude: [0, 0]
  - waypoint: [0, 0, -2]
  - land: [0, 0]

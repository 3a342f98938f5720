# A 3 m square at 3 m, flown rolled 10 degrees on two legs, an orbit, then home and land.
# Positions: metres north, east, down from home; angles in degrees. `tri-gcs mission fly` it.
items:
  - takeoff: 3
  - speed: 1.0
  - waypoint: [3, 0, -3]
    hold: 1
  - attitude: [10, 0]          # roll 10 deg, pitch 0: held on the following legs
  - waypoint: [3, 3, -3]
  - waypoint: [0, 3, -3]
    yaw: 90
  - attitude: [0, 0]
  - orbit: {centre: [1.5, 1.5], down: -3, radius: 1.5, speed: 0.8, turns: 1, yaw: centre}
  - loiter: 2
  - land: [0, 0]

"""Normal draws from a ``random.Random``, bit for bit those of its ``gauss``, at a fraction of the cost.

``random.Random.gauss`` is written in Python (Lib/random.py): from the sensors' compiled code each of a
period's 17 draws (IMU 12, magnetometer 3, barometer 2; 9 more when a GPS fix is due) still ran the
interpreter (about 0.5 µs each on this machine, half the sensors' time).
This is the same algorithm (Box-Muller, the second value of a pair kept for the next draw; the same
operations in the same order, libm's log, sqrt, cos and sin, as Python's math module calls) over the
generator's C ``random()``, so a seeded stream gives the same numbers as before, which
tests/test_sensors.py checks against ``random.Random.gauss`` itself. Compiled with the sensors
(native/build.py); pure Python it is as fast as ``gauss``.

One stream per generator, and every draw of that generator through it: the pair's second value lives
here, not in the generator's own ``gauss_next``.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable

TWOPI = 2.0 * math.pi  # as random.py's


class NormalStream:
    def __init__(self, rng: random.Random) -> None:
        self._uniform: Callable[[], float] = rng.random
        self._next = 0.0
        self._has_next = False

    def gauss(self, mu: float, sigma: float) -> float:
        """The next N(mu, sigma^2) draw: ``rng.gauss(mu, sigma)``'s value."""
        if self._has_next:
            self._has_next = False
            z = self._next
        else:
            uniform = self._uniform
            x2pi = uniform() * TWOPI
            g2rad = math.sqrt(-2.0 * math.log(1.0 - uniform()))
            z = math.cos(x2pi) * g2rad
            self._next = math.sin(x2pi) * g2rad
            self._has_next = True
        return mu + z * sigma

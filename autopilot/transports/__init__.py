"""Byte transports behind one small interface (``base.Transport``), so the loops never know which
they have: UDP (``udp.py``), TCP (``tcp.py``) and zenoh (``zenoh_link.py``), chosen by endpoint string
(``endpoints.py``) for the ground-station link (``--mavlink``, ``--zenoh``) and the sim link (``--sim``)."""

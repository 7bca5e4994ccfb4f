"""The bus: the only code that imports zenoh (sessions, key expressions, typed publish and
subscribe, an in-memory fake held to it), and the bare zenoh chain the bench compares with."""

"""The emulator's own bad radio link: seeded loss, latency, jitter, reordering.

``impairment`` (the pure model of one direction) and ``impaired_link`` (a
`protocol.link.UdpLink` with it applied both ways, on vehicle time).
"""

#!/usr/bin/env python3
"""Records every message an INDI server sends (the `message` attribute of its elements), one a line,
as a plain INDI client on 127.0.0.1:PORT: indi_messages.py PORT OUTFILE. For the INDI tests, which
count what the driver says (one message per change, not per poll)."""
import re
import socket
import sys

port, path = int(sys.argv[1]), sys.argv[2]
s = socket.create_connection(("127.0.0.1", port))
s.sendall(b'<getProperties version="1.7"/>')
out = open(path, "w", buffering=1)
buf = b""
tag = re.compile(rb"<(def|set|new|del)\w*Vector\b[^>]*>|<message\b[^>]*>")
msg = re.compile(rb'message="([^"]*)"')
while True:
    d = s.recv(65536)
    if not d:
        break
    buf += d
    last = 0
    for m in tag.finditer(buf):
        mm = msg.search(m.group(0))
        if mm:
            out.write(mm.group(1).decode(errors="replace").replace("&apos;", "'").replace("&quot;", '"') + "\n")
        last = m.end()
    buf = buf[last:]
    if len(buf) > 1 << 20:
        buf = buf[-4096:]

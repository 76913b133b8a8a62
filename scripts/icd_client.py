#!/usr/bin/env python3
"""A small TCS client for the ICD (docs/icd.md): sends command lines, prints every reply line.

    scripts/icd_client.py [--host 127.0.0.1] [--port 7700] [--timeout S] [--no-tlm] [COMMAND ...]

With COMMANDs (each one argument, e.g. 'PRESET 120 60 5'), sends them one at a time, waits for each
reply (TLM records of a subscription are printed as they come) and exits 0 if every reply was OK, 1 if
one was ERR, 2 on a connection problem or no reply within --timeout. Without, reads lines from stdin
(an interactive session, as with nc) until end of input, then waits for the last reply.
"""
import argparse
import socket
import sys
import time


def main():
    ap = argparse.ArgumentParser(description="ICD client (docs/icd.md)")
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=7700)
    ap.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for each reply (default 5)")
    ap.add_argument("--no-tlm", action="store_true", help="print only the replies, not the TLM records")
    ap.add_argument("commands", nargs="*")
    a = ap.parse_args()
    try:
        s = socket.create_connection((a.host, a.port), timeout=a.timeout)
    except OSError as e:
        print(f"icd_client: cannot connect to {a.host}:{a.port}: {e}", file=sys.stderr)
        return 2
    buf = b""

    def reply():
        """Next reply line (TLM records printed on the way), or None on timeout or close."""
        nonlocal buf
        end = time.monotonic() + a.timeout
        while True:
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                text = line.decode(errors="replace").rstrip("\r")
                if not text.startswith("TLM "):
                    print(text, flush=True)
                    return text
                if not a.no_tlm:
                    print(text, flush=True)
            left = end - time.monotonic()
            if left <= 0:
                return None
            s.settimeout(left)
            try:
                d = s.recv(4096)
            except (socket.timeout, OSError):
                return None
            if not d:
                return None
            buf += d

    commands = a.commands or (l.rstrip("\n") for l in sys.stdin)
    status = 0
    for c in commands:
        if not c.strip():
            continue
        try:
            s.sendall(c.encode() + b"\n")
        except OSError as e:
            print(f"icd_client: send failed: {e}", file=sys.stderr)
            return 2
        r = reply()
        if r is None:
            print(f"icd_client: no reply to '{c}' within {a.timeout:g} s", file=sys.stderr)
            return 2
        if r.startswith("ERR"):
            status = 1
    s.close()
    return status


if __name__ == "__main__":
    sys.exit(main())

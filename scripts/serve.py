#!/usr/bin/env python3
"""Serves a built app folder (dist/) on 127.0.0.1 as a static host that
reads the folder's `_headers` file (web/_headers: COOP/COEP, so the page
is cross-origin isolated and Mapper's CPU fallback gets its threads).

    python3 scripts/serve.py DIR PORT
"""
import fnmatch
import functools
import http.server
import sys


def read_rules(path):
    """`_headers`: a line starting with "/" opens a path pattern ("*"
    matches anything); the indented "Name: value" lines below are its."""
    rules = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("/"):
                rules.append((line.strip(), []))
            elif line[:1].isspace() and line.strip() and ":" in line and rules:
                name, value = line.split(":", 1)
                rules[-1][1].append((name.strip(), value.strip()))
    return rules


class Handler(http.server.SimpleHTTPRequestHandler):
    rules = []

    def end_headers(self):
        path = self.path.split("?", 1)[0].split("#", 1)[0]
        for pattern, headers in self.rules:
            if fnmatch.fnmatchcase(path, pattern):
                for name, value in headers:
                    self.send_header(name, value)
        super().end_headers()


def main():
    root, port = sys.argv[1], int(sys.argv[2])
    Handler.rules = read_rules(f"{root}/_headers")
    Handler.extensions_map = {**Handler.extensions_map, ".wasm": "application/wasm", ".js": "text/javascript"}
    handler = functools.partial(Handler, directory=root)
    with http.server.ThreadingHTTPServer(("127.0.0.1", port), handler) as httpd:
        httpd.serve_forever()


if __name__ == "__main__":
    main()

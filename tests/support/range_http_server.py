#!/usr/bin/python3
"""Serves one directory over HTTP on 127.0.0.1 with byte ranges, as the servers GDAL's /vsicurl/
reads from do (Python's http.server answers a Range request with the whole file, and GDAL then
refuses it). Usage: range_http_server.py DIR PORT_FILE; "PORT PID" is written to PORT_FILE once
the server listens (the PID to stop it by). Test support only, not part of urbandict."""
import http.server
import os
import re
import sys


class RangeHandler(http.server.SimpleHTTPRequestHandler):
    def send_head(self):
        wanted = re.fullmatch(r"bytes=(\d+)-(\d*)", self.headers.get("Range", ""))
        path = self.translate_path(self.path)
        if wanted is None or not os.path.isfile(path):
            return super().send_head()
        size = os.path.getsize(path)
        first = int(wanted.group(1))
        last = min(int(wanted.group(2)) if wanted.group(2) else size - 1, size - 1)
        if first >= size:
            self.send_error(416)
            return None
        with open(path, "rb") as f:
            f.seek(first)
            self.body = f.read(last - first + 1)
        self.send_response(206)
        self.send_header("Content-Type", "application/octet-stream")
        self.send_header("Content-Range", f"bytes {first}-{last}/{size}")
        self.send_header("Content-Length", str(len(self.body)))
        self.send_header("Accept-Ranges", "bytes")
        self.end_headers()
        return None

    def do_GET(self):
        self.body = None
        f = self.send_head()
        if self.body is not None:
            self.wfile.write(self.body)
        elif f is not None:
            try:
                self.copyfile(f, self.wfile)
            finally:
                f.close()

    def end_headers(self):
        if self.command == "HEAD" or not self.headers.get("Range"):
            self.send_header("Accept-Ranges", "bytes")
        super().end_headers()

    def log_message(self, *args):
        pass


def main():
    directory, port_file = sys.argv[1], sys.argv[2]
    handler = lambda *a, **k: RangeHandler(*a, directory=directory, **k)
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    with open(port_file + ".tmp", "w") as f:
        f.write(f"{server.server_address[1]} {os.getpid()}")
    os.rename(port_file + ".tmp", port_file)
    server.serve_forever()


if __name__ == "__main__":
    main()

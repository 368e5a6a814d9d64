"""A static HTTP server for the tests of `http://` locations (tests/it/storage_http.rs), standard
library only: GET and HEAD of the files under ROOT with single byte ranges (206 with
Content-Range; 416 for a range past the end), Last-Modified and ETag headers. It binds
127.0.0.1 on a free port, prints the port on stdout, and counts the requests it served and the
ranged ones in ROOT/../requests.log, one line each: METHOD PATH RANGE.

    python3 range_server.py ROOT"""

import email.utils
import http.server
import os
import re
import sys


class Handler(http.server.BaseHTTPRequestHandler):
    root = "."

    def log_message(self, fmt, *args):
        pass

    def _file(self):
        path = os.path.normpath(os.path.join(self.root, self.path.split("?")[0].lstrip("/")))
        if not path.startswith(os.path.abspath(self.root)) or not os.path.isfile(path):
            return None
        return path

    def _serve(self, body):
        path = self._file()
        rng = self.headers.get("Range", "")
        with open(os.path.join(self.root, "..", "requests.log"), "a") as log:
            log.write(f"{self.command} {self.path} {rng or '-'}\n")
        if path is None:
            self.send_error(404)
            return
        data = open(path, "rb").read()
        size = len(data)
        stat = os.stat(path)
        start, end, status = 0, size - 1, 200
        m = re.fullmatch(r"bytes=(\d*)-(\d*)", rng.strip()) if rng else None
        if m:
            a, b = m.groups()
            if a == "":
                start, end = max(0, size - int(b)), size - 1
            else:
                start, end = int(a), min(size - 1, int(b)) if b else size - 1
            if start >= size:
                self.send_response(416)
                self.send_header("Content-Range", f"bytes */{size}")
                self.end_headers()
                return
            status = 206
        self.send_response(status)
        self.send_header("Content-Length", str(end - start + 1))
        self.send_header("Accept-Ranges", "bytes")
        self.send_header("Last-Modified", email.utils.formatdate(stat.st_mtime, usegmt=True))
        self.send_header("ETag", f'"{stat.st_mtime_ns:x}-{size:x}"')
        if status == 206:
            self.send_header("Content-Range", f"bytes {start}-{end}/{size}")
        self.end_headers()
        if body:
            self.wfile.write(data[start:end + 1])

    def do_GET(self):
        self._serve(True)

    def do_HEAD(self):
        self._serve(False)


def main(root):
    Handler.root = os.path.abspath(root)
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    print(server.server_address[1], flush=True)
    server.serve_forever()


if __name__ == "__main__":
    main(sys.argv[1])

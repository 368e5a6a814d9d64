"""A local Google Cloud Storage server for the `gs://` tests (tests/it/storage_gcs.rs):
gcp-storage-emulator (PyPI, pinned in tests/python/gcs-requirements.txt; `.ci/run` installs it
into target/gcs-venv), in memory, with the XML API calls that `object_store`'s GCS client makes
and the emulator does not serve added here, on the emulator's own storage:

- `GET /BUCKET?list-type=2&prefix=P` (with `delimiter`, `max-keys`, `start-after`,
  `continuation-token`): the object listing as `ListBucketResult` XML, which is what
  `object_store` lists with (the emulator lists only through the JSON API); an unknown bucket is
  404 `NoSuchBucket`, as GCS answers;
- `HEAD /BUCKET/OBJECT`: the object's headers without its body (the emulator has no HEAD);
- `DELETE /BUCKET/OBJECT`: 204, or 404 when there is no such object (the emulator deletes only
  through the JSON API);
- the `ETag`, `Last-Modified` and `x-goog-generation` headers on the answers to
  `GET /BUCKET/OBJECT` and `PUT /BUCKET/OBJECT`, which `object_store` requires (the emulator
  sends none of them);
- `PUT /BUCKET/OBJECT` of an empty object (the emulator's handler fails on an empty body);
- bucket names percent-encoded in XML API paths (`object_store` sends `-` as `%2D`): decoded
  before routing, since the emulator's routes match only unencoded bucket names.

The emulator's own handlers serve the rest: the JSON API (the tests make buckets with it), and
the XML API's object GET, with single byte ranges (206 and `Content-Range`), and PUT. Requests
are served one at a time, as the emulator serves them; nothing checks credentials.

    python gcs_emulator.py [--host 127.0.0.1] [--port 0]

binds HOST:PORT (port 0: a free one) and prints the port on stdout when it listens."""

import argparse
import email.utils
import re
import sys
from datetime import datetime
from functools import partial
from http import HTTPStatus
from http.server import HTTPServer
from urllib.parse import unquote, urlparse
from xml.sax.saxutils import escape

from gcp_storage_emulator import server
from gcp_storage_emulator.exceptions import NotFound
from gcp_storage_emulator.storage import Storage

# The emulator's XML API route: /BUCKET/OBJECT (the object name percent-encoded).
XML_OBJECT = r"^/(?P<bucket_name>[-.\w]+)/(?P<object_id>.*[^/]+)$"
# Added: /BUCKET, the XML API's bucket listing (placed after every route of the emulator, so
# that /b and /wipe keep their meaning).
XML_BUCKET = r"^/(?P<bucket_name>[-.\w]+)/?$"


def _http_date(iso):
    """An object resource's RFC 3339 time (e.g. 2026-12-25T11:06:51.123456Z) as an HTTP date."""
    dt = datetime.strptime(iso.replace("Z", "+0000"), "%Y-%m-%dT%H:%M:%S.%f%z")
    return email.utils.format_datetime(dt, usegmt=True)


def _object_headers(obj):
    return {
        "ETag": '"{}"'.format(obj["etag"]),
        "Last-Modified": _http_date(obj["updated"]),
        "x-goog-generation": str(obj["generation"]),
    }


def _xml_error(response, status, code, message):
    response.status = status
    body = "<?xml version='1.0' encoding='UTF-8'?><Error><Code>{}</Code><Message>{}</Message>"
    body = body.format(code, escape(message)) + "</Error>"
    response.write_file(body.encode(), "application/xml")


def _with_object_headers(handler):
    """`handler` (the emulator's XML GET or PUT), then the object's ETag, Last-Modified and
    generation on a successful answer."""

    def wrapped(request, response, storage, *args, **kwargs):
        handler(request, response, storage, *args, **kwargs)
        if response.status in (HTTPStatus.OK, HTTPStatus.PARTIAL_CONTENT):
            try:
                obj = storage.get_file_obj(
                    request.params["bucket_name"], request.params["object_id"]
                )
            except NotFound:
                return
            for k, v in _object_headers(obj).items():
                response[k] = v

    return wrapped


def _empty_body_as_bytes(handler):
    """The emulator reads an empty body as None, which its XML PUT cannot take the length of."""

    def wrapped(request, response, storage, *args, **kwargs):
        if request.data is None:
            request._data = b""
        handler(request, response, storage, *args, **kwargs)

    return wrapped


def xml_delete(request, response, storage, *args, **kwargs):
    try:
        storage.delete_file(request.params["bucket_name"], request.params["object_id"])
        response.status = HTTPStatus.NO_CONTENT
    except NotFound:
        _xml_error(response, HTTPStatus.NOT_FOUND, "NoSuchKey", "The specified key does not exist.")


def xml_list(request, response, storage, *args, **kwargs):
    """ListObjectsV2's shape, as GCS's XML API answers `list-type=2`."""
    q = {k: v[0] for k, v in request.query.items()}
    if q.get("list-type") != "2":
        response.status = HTTPStatus.NOT_IMPLEMENTED
        return
    bucket = request.params["bucket_name"]
    prefix = q.get("prefix") or None
    delimiter = q.get("delimiter") or None
    try:
        files, prefixes = storage.get_file_list(bucket, prefix, delimiter)
    except NotFound:
        _xml_error(
            response, HTTPStatus.NOT_FOUND, "NoSuchBucket", "The specified bucket does not exist."
        )
        return
    max_keys = int(q.get("max-keys", "1000"))
    after = q.get("continuation-token") or q.get("start-after") or ""
    entries = [("key", f["name"], f) for f in files] + [("prefix", p, None) for p in prefixes]
    entries = sorted((e for e in entries if e[1] > after), key=lambda e: e[1])
    page, rest = entries[:max_keys], entries[max_keys:]
    out = ["<?xml version='1.0' encoding='UTF-8'?>"]
    out.append('<ListBucketResult xmlns="http://doc.s3.amazonaws.com/2006-03-01">')
    out.append("<Name>{}</Name><Prefix>{}</Prefix>".format(escape(bucket), escape(prefix or "")))
    out.append("<KeyCount>{}</KeyCount><MaxKeys>{}</MaxKeys>".format(len(page), max_keys))
    out.append("<IsTruncated>{}</IsTruncated>".format("true" if rest else "false"))
    if rest:
        out.append("<NextContinuationToken>{}</NextContinuationToken>".format(escape(page[-1][1])))
    for kind, name, f in page:
        if kind == "key":
            out.append(
                "<Contents><Key>{}</Key><Generation>{}</Generation><LastModified>{}</LastModified>"
                '<ETag>"{}"</ETag><Size>{}</Size></Contents>'.format(
                    escape(name), f["generation"], f["updated"], escape(f["etag"]), f["size"]
                )
            )
        else:
            out.append("<CommonPrefixes><Prefix>{}</Prefix></CommonPrefixes>".format(escape(name)))
    out.append("</ListBucketResult>")
    response.write_file("".join(out).encode(), "application/xml")


def _handlers():
    routes = []
    for regex, methods in server.HANDLERS:
        if regex == XML_OBJECT:
            methods = dict(methods)
            methods[server.GET] = _with_object_headers(methods[server.GET])
            methods[server.PUT] = _with_object_headers(_empty_body_as_bytes(methods[server.PUT]))
            methods[server.DELETE] = xml_delete
        routes.append((regex, methods))
    if XML_OBJECT not in [r for r, _ in routes]:
        sys.exit("gcs_emulator.py: this gcp-storage-emulator has no XML object route")
    routes.append((XML_BUCKET, {server.GET: xml_list}))
    return tuple(routes)


class Handler(server.RequestHandler):
    def _decode_bucket(self):
        """The first segment of an XML API path (the bucket) decoded: the emulator's routes
        match `[-.\\w]+` on the raw path. The object name stays encoded: the emulator decodes it."""
        path, sep, query = self.path.partition("?")
        first, slash, rest = path[1:].partition("/")
        if first not in ("storage", "upload", "download", "batch"):
            self.path = "/" + unquote(first) + slash + rest + sep + query

    def do_GET(self):
        self._decode_bucket()
        super().do_GET()

    def do_PUT(self):
        self._decode_bucket()
        super().do_PUT()

    def do_DELETE(self):
        self._decode_bucket()
        super().do_DELETE()

    def do_HEAD(self):
        self._decode_bucket()
        m = re.fullmatch(XML_OBJECT, urlparse(self.path).path)
        try:
            if not m:
                raise NotFound
            obj = self.storage.get_file_obj(unquote(m["bucket_name"]), unquote(m["object_id"]))
        except NotFound:
            self.send_response(HTTPStatus.NOT_FOUND)
            self.send_header("Content-Length", "0")
            self.end_headers()
            return
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", obj.get("contentType") or "application/octet-stream")
        self.send_header("Content-Length", str(obj["size"]))
        for k, v in _object_headers(obj).items():
            self.send_header(k, v)
        self.end_headers()

    def log_message(self, format, *args):
        pass


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=0)
    args = p.parse_args()
    server.HANDLERS = _handlers()
    storage = Storage(use_memory_fs=True)
    httpd = HTTPServer((args.host, args.port), partial(Handler, storage))
    print(httpd.server_address[1], flush=True)
    try:
        httpd.serve_forever()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()

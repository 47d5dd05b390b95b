"""A webhook receiver for the feed's delivery test, run in its own process.

Fails a seeded pseudo-random half of the requests (HTTP 503), checks every request's
HMAC-SHA256 signature over the exact body with the shared secret (a bad one is answered
401 and logged as such), and appends every request it accepted to a JSON-lines log:
{"key", "section", "revision", "signature_ok"}. Usage: flaky_receiver.py PORT SECRET LOG SEED [--always-ok] (the benchmark's receiver)
"""

from __future__ import annotations

import hashlib
import hmac
import http.server
import json
import random
import sys


def main() -> None:
    port, secret, log_path, seed = int(sys.argv[1]), sys.argv[2].encode(), sys.argv[3], int(sys.argv[4])
    rng = random.Random(seed)
    fail_fraction = 0.0 if "--always-ok" in sys.argv[5:] else 0.5
    log = open(log_path, "a", buffering=1)

    class Handler(http.server.BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def do_POST(self) -> None:  # noqa: N802 (http.server's name)
            body = self.rfile.read(int(self.headers.get("Content-Length", "0")))
            want = "sha256=" + hmac.new(secret, body, hashlib.sha256).hexdigest()
            got = self.headers.get("X-Corrmon-Signature", "")
            ok = hmac.compare_digest(want, got)
            if not ok:
                self._answer(401)
                return
            if rng.random() < fail_fraction:
                self._answer(503)
                return
            doc = json.loads(body)
            log.write(json.dumps({
                "key": self.headers.get("Idempotency-Key"),
                "body_key": doc["idempotency_key"],
                "section": doc["alert"]["section_id"],
                "alert_id": doc["alert_id"],
                "revision": doc["revision"],
                "signature_ok": ok,
            }) + "\n")
            self._answer(200)

        def _answer(self, code: int) -> None:
            self.send_response(code)
            self.send_header("Content-Length", "0")
            self.end_headers()

        def log_message(self, *args) -> None:
            pass

    http.server.ThreadingHTTPServer(("127.0.0.1", port), Handler).serve_forever()


if __name__ == "__main__":
    main()

"""A real S3 API on loopback for tests: moto's server mode (``ThreadedMotoServer``) on 127.0.0.1, a free port.

``S3Server.env()`` is the environment a ``smart`` subprocess needs to reach it (``AWS_ENDPOINT_URL``, a fake key
pair, a region); ``upload`` copies a local folder into a bucket through pyarrow's S3 filesystem, as a user's
``aws s3 cp --recursive`` would. Nothing leaves the machine.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import pyarrow.fs as pafs

FAKE_ACCESS_KEY = "AKIAFAKETESTKEY00001"
FAKE_SECRET_KEY = "fake-secret-Zq8vN3wX7pL2mK9rT4yB6cD1"  # must never appear in logs, manifests, errors, caches


class S3Server:
    def __init__(self) -> None:
        from moto.server import ThreadedMotoServer

        logging.getLogger("werkzeug").setLevel(logging.ERROR)  # one line per request otherwise
        self._server = ThreadedMotoServer(ip_address="127.0.0.1", port=0, verbose=False)
        self._server.start()
        host, port = self._server.get_host_and_port()
        self.endpoint = f"http://{host}:{port}"

    def env(self, **extra: str) -> dict[str, str]:
        env = {k: v for k, v in os.environ.items() if not k.startswith("AWS_")}
        env.update(
            AWS_ENDPOINT_URL=self.endpoint,
            AWS_ACCESS_KEY_ID=FAKE_ACCESS_KEY,
            AWS_SECRET_ACCESS_KEY=FAKE_SECRET_KEY,
            AWS_REGION="us-east-1",
            AWS_EC2_METADATA_DISABLED="true",
            COLUMNS="200",
        )
        env.update(extra)
        return env

    def filesystem(self) -> pafs.S3FileSystem:
        return pafs.S3FileSystem(
            access_key=FAKE_ACCESS_KEY,
            secret_key=FAKE_SECRET_KEY,
            endpoint_override=self.endpoint,
            region="us-east-1",
            allow_bucket_creation=True,
            allow_bucket_deletion=True,
        )

    def client(self):
        """A boto3 S3 client of the server (bucket creation and ACLs: what pyarrow.fs does not do)."""
        import boto3

        return boto3.client(
            "s3",
            endpoint_url=self.endpoint,
            aws_access_key_id=FAKE_ACCESS_KEY,
            aws_secret_access_key=FAKE_SECRET_KEY,
            region_name="us-east-1",
        )

    def bucket(self, name: str, public: bool = False) -> str:
        """Create bucket ``name`` (``public``: readable without credentials); returns ``s3://name``."""
        client = self.client()
        client.create_bucket(Bucket=name, **({"ACL": "public-read"} if public else {}))
        return f"s3://{name}"

    def upload(self, local: Path, uri: str, public: bool = False) -> str:
        """Every file under ``local`` to ``uri`` (``s3://bucket/prefix``), keys relative to ``local``."""
        fs = self.filesystem()
        base = uri.removeprefix("s3://").rstrip("/")
        for f in sorted(p for p in local.rglob("*") if p.is_file()):
            with fs.open_output_stream(f"{base}/{f.relative_to(local).as_posix()}") as out:
                out.write(f.read_bytes())
        if public:
            client = self.client()
            bucket, _, prefix = base.partition("/")
            for f in sorted(p for p in local.rglob("*") if p.is_file()):
                key = f"{prefix}/{f.relative_to(local).as_posix()}" if prefix else f.relative_to(local).as_posix()
                client.put_object_acl(Bucket=bucket, Key=key, ACL="public-read")
        return uri

    def keys(self, uri: str) -> list[str]:
        """Every object key under ``uri``, relative to it."""
        fs = self.filesystem()
        base = uri.removeprefix("s3://").rstrip("/")
        infos = fs.get_file_info(pafs.FileSelector(base, recursive=True, allow_not_found=True))
        return sorted(i.path[len(base) + 1 :] for i in infos if i.type == pafs.FileType.File)

    def read(self, uri: str) -> bytes:
        with self.filesystem().open_input_stream(uri.removeprefix("s3://")) as fh:
            return bytes(fh.read())

    def stop(self) -> None:
        self._server.stop()

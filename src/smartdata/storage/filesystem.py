"""The pyarrow filesystem of a URI, configured from the store's standard environment, and its errors.

* S3 (``s3://``): credentials from the AWS SDK's default chain (``AWS_ACCESS_KEY_ID`` / ``AWS_SECRET_ACCESS_KEY`` /
  ``AWS_SESSION_TOKEN``, ``AWS_PROFILE`` with ``~/.aws/credentials`` and ``~/.aws/config``, instance roles);
  ``AWS_ENDPOINT_URL_S3`` or ``AWS_ENDPOINT_URL`` for S3-compatible stores (MinIO, Ceph, R2, a loopback server);
  ``AWS_REGION`` / ``AWS_DEFAULT_REGION``, else the bucket's region is asked once (AWS only). Anonymous access
  (public buckets, the AWS CLI's ``--no-sign-request``): ``?anonymous=true`` on the URI, or
  ``AWS_NO_SIGN_REQUEST=YES`` for every S3 URI of the process (as GDAL reads it).
* GCS (``gs://``): Google's default credentials (``GOOGLE_APPLICATION_CREDENTIALS``, the metadata server);
  ``STORAGE_EMULATOR_HOST`` for an emulator; ``?anonymous=true`` for public buckets.

Filesystems are made once per process and setting (a forked or spawned worker makes its own). Errors become one
:class:`StorageError` naming the URI and what to check; the values of the secret variables are removed from any
text a store sends back.
"""

from __future__ import annotations

import os
from urllib.parse import urlsplit

import pyarrow.fs as pafs

from ..errors import StorageError
from .uri import StorageURI

SECRET_VARIABLES = ("AWS_SECRET_ACCESS_KEY", "AWS_SESSION_TOKEN", "AWS_ACCESS_KEY_ID")
_FILESYSTEMS: dict[tuple, pafs.FileSystem] = {}
_REGIONS: dict[str, str] = {}


def _env_true(name: str) -> bool:
    return os.environ.get(name, "").strip().lower() in ("1", "true", "yes", "on")


def _endpoint(*names: str) -> tuple[str, str] | None:
    """(scheme, host[:port]) of the first endpoint variable set."""
    for name in names:
        url = os.environ.get(name, "").strip()
        if url:
            parts = urlsplit(url if "://" in url else f"https://{url}")
            return parts.scheme or "https", parts.netloc + parts.path.rstrip("/")
    return None


def filesystem_for(uri: StorageURI) -> pafs.FileSystem:
    """The (cached) pyarrow filesystem that reads and writes ``uri``."""
    if uri.scheme == "s3":
        endpoint = _endpoint("AWS_ENDPOINT_URL_S3", "AWS_ENDPOINT_URL")
        anonymous = uri.anonymous or _env_true("AWS_NO_SIGN_REQUEST")
        region = os.environ.get("AWS_REGION") or os.environ.get("AWS_DEFAULT_REGION") or ""
        if not region and endpoint is None:
            region = _bucket_region(uri)
        key: tuple = ("s3", anonymous, endpoint, region or "us-east-1")
        if key not in _FILESYSTEMS:
            _FILESYSTEMS[key] = pafs.S3FileSystem(
                anonymous=anonymous,
                region=region or "us-east-1",
                endpoint_override=endpoint[1] if endpoint else None,
                scheme="http" if endpoint and endpoint[0] == "http" else "https",
            )
        return _FILESYSTEMS[key]
    endpoint = _endpoint("STORAGE_EMULATOR_HOST")
    key = ("gs", uri.anonymous or endpoint is not None, endpoint)
    if key not in _FILESYSTEMS:
        _FILESYSTEMS[key] = pafs.GcsFileSystem(
            anonymous=key[1],
            endpoint_override=endpoint[1] if endpoint else None,
            scheme="http" if endpoint and endpoint[0] == "http" else "https",
        )
    return _FILESYSTEMS[key]


def _bucket_region(uri: StorageURI) -> str:
    """The AWS region of the bucket (one request, cached); us-east-1 when it cannot be told."""
    if uri.bucket not in _REGIONS:
        try:
            _REGIONS[uri.bucket] = pafs.resolve_s3_region(uri.bucket)
        except (OSError, ValueError):
            _REGIONS[uri.bucket] = "us-east-1"
    return _REGIONS[uri.bucket]


def redact_secrets(text: str) -> str:
    """``text`` with the values of the secret variables (``SECRET_VARIABLES``) replaced."""
    for name in SECRET_VARIABLES:
        value = os.environ.get(name, "")
        if len(value) >= 4:
            text = text.replace(value, "REDACTED")
    return text


def storage_error(uri: object, action: str, exc: BaseException) -> StorageError:
    """One line: the URI, what failed, what the store said (first line, secrets removed) and what to check."""
    said = redact_secrets(str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__)[:300]
    text = str(uri)
    hint = (
        "check the credentials (AWS_ACCESS_KEY_ID / AWS_PROFILE), the endpoint (AWS_ENDPOINT_URL) and the bucket; a "
        "public bucket reads with ?anonymous=true"
        if text.startswith("s3://")
        else "check the credentials (GOOGLE_APPLICATION_CREDENTIALS) and the bucket; a public bucket reads with "
        "?anonymous=true"
    )
    return StorageError(f"{text}: cannot {action} ({said}); {hint}")

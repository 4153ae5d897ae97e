"""Object-store URIs: ``s3://bucket/key``, ``gs://bucket/key`` (``gcs://`` is read as ``gs://``).

A URI names a bucket and a key (a "folder" is a key prefix; no trailing slash is kept). One option may follow as
a query: ``?anonymous=true`` reads a public bucket without credentials (the AWS CLI's ``--no-sign-request``), e.g.
``s3://argoverse/datasets/av2/motion-forecasting/train?anonymous=true``; it travels with every key under the URI,
so workers on other machines read the same way. Credentials never go in a URI (they would reach logs, manifests
and cache keys): a query naming a key or a token is refused, and the store's own environment variables and
profiles are used instead (``filesystem.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from urllib.parse import parse_qsl

from ..errors import ConfigError

SCHEMES = {"s3": "s3", "gs": "gs", "gcs": "gs"}
_TRUE = ("1", "true", "yes")
_FALSE = ("0", "false", "no")
OPTIONS = ("anonymous",)


def is_uri(text: str | object) -> bool:
    """Whether ``text`` is an object-store URI (anything else is a local path)."""
    return isinstance(text, str) and text.split("://", 1)[0].lower() in SCHEMES and "://" in text


@dataclass(frozen=True, order=True)
class StorageURI:
    """``scheme://bucket/key``; ``key`` has neither a leading nor a trailing slash ("" for the bucket itself)."""

    scheme: str  # "s3" or "gs"
    bucket: str
    key: str = ""
    anonymous: bool = False  # read without credentials (public buckets)

    def __str__(self) -> str:
        base = f"{self.scheme}://{self.bucket}/{self.key}" if self.key else f"{self.scheme}://{self.bucket}"
        return f"{base}?anonymous=true" if self.anonymous else base

    @property
    def fs_path(self) -> str:
        """The path pyarrow's filesystems take: ``bucket/key``."""
        return f"{self.bucket}/{self.key}" if self.key else self.bucket

    @property
    def name(self) -> str:
        return self.key.rsplit("/", 1)[-1] if self.key else self.bucket

    def child(self, *parts: str) -> StorageURI:
        keys = [self.key] if self.key else []
        for part in parts:
            keys.extend(p for p in str(part).split("/") if p and p != ".")
        return replace(self, key="/".join(keys))

    def parent(self) -> StorageURI:
        return replace(self, key=self.key.rsplit("/", 1)[0] if "/" in self.key else "")


def parse_uri(text: str, setting: str = "the path") -> StorageURI:
    """``text`` as a :class:`StorageURI`; a malformed URI, an unknown option or a credential in it is a
    :class:`ConfigError` that names ``setting`` (what the user must change)."""
    scheme, _, rest = text.partition("://")
    scheme = SCHEMES.get(scheme.lower(), "")
    if not scheme:
        raise ConfigError(f"{setting}: {text!r} is not an s3:// or gs:// URI")
    rest, _, query = rest.partition("?")
    bucket, _, key = rest.partition("/")
    if not bucket or "@" in bucket:
        where = "names no bucket" if not bucket else "holds credentials (user@bucket)"
        raise ConfigError(
            f"{setting}: the URI {scheme}://{bucket.rpartition('@')[2]}/… {where}; write {scheme}://BUCKET/KEY and "
            "give credentials through the environment (AWS_ACCESS_KEY_ID / AWS_PROFILE, GOOGLE_APPLICATION_CREDENTIALS)"
        )
    anonymous = False
    for name, value in parse_qsl(query, keep_blank_values=True):
        if name != "anonymous":
            what = "credentials" if any(s in name.lower() for s in ("key", "secret", "token", "sig")) else "options"
            raise ConfigError(
                f"{setting}: {scheme}://{bucket}/{key} has the query option {name!r}; URIs take no {what} (known "
                f"options: {', '.join(OPTIONS)}). Give credentials and endpoints through the environment "
                "(AWS_ACCESS_KEY_ID, AWS_PROFILE, AWS_ENDPOINT_URL, GOOGLE_APPLICATION_CREDENTIALS)"
            )
        if value.lower() not in _TRUE + _FALSE:
            raise ConfigError(f"{setting}: anonymous={value!r} in {scheme}://{bucket}/{key}; use true or false")
        anonymous = value.lower() in _TRUE
    return StorageURI(scheme, bucket, "/".join(p for p in key.split("/") if p and p != "."), anonymous)

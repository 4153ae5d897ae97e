"""``ObjectPath``: a key of an object store with the part of ``pathlib.Path`` the project uses.

``/``, ``name``, ``stem``, ``suffix``, ``parent``, ``exists``, ``is_file``, ``is_dir``, ``iterdir``, ``read_bytes``,
``read_text``, ``stat().st_size``, ``unlink`` and ``mkdir`` (a no-op: object stores have no folders) behave as on
a local path, so code that reads a dataset or an input folder takes either. Writing goes through
``object_writes.py`` (atomic publication); an object store has no rename and no lock. ``ObjectPath`` has no
``__fspath__`` on purpose: handing one to ``open()`` or ``Path()`` fails at once instead of reading a local file
called ``s3:/…``. Every failed request is one :class:`StorageError` naming the URI.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import NamedTuple

import pyarrow as pa
import pyarrow.fs as pafs

from .filesystem import filesystem_for, storage_error
from .uri import StorageURI, parse_uri


class ObjectStat(NamedTuple):
    st_size: int
    st_mtime_ns: int


@dataclass(frozen=True, order=True)
class ObjectPath:
    uri: StorageURI

    @classmethod
    def parse(cls, text: str, setting: str = "the path") -> ObjectPath:
        return cls(parse_uri(text, setting))

    def __str__(self) -> str:
        return str(self.uri)

    def __truediv__(self, part: str) -> ObjectPath:
        return ObjectPath(self.uri.child(str(part)))

    @property
    def name(self) -> str:
        return self.uri.name

    @property
    def suffix(self) -> str:
        name = self.name
        return name[name.rindex(".") :] if "." in name.lstrip(".") else ""

    @property
    def stem(self) -> str:
        return self.name[: len(self.name) - len(self.suffix)] if self.suffix else self.name

    @property
    def parent(self) -> ObjectPath:
        return ObjectPath(self.uri.parent())

    @property
    def fs(self) -> pafs.FileSystem:
        return filesystem_for(self.uri)

    @property
    def fs_path(self) -> str:
        return self.uri.fs_path

    def info(self) -> pafs.FileInfo:
        try:
            return self.fs.get_file_info(self.fs_path)
        except (OSError, ValueError) as exc:
            raise storage_error(self, "look it up", exc) from None

    def exists(self) -> bool:
        return self.info().type != pafs.FileType.NotFound

    def is_file(self) -> bool:
        return self.info().type == pafs.FileType.File

    def is_dir(self) -> bool:
        return self.info().type == pafs.FileType.Directory

    def stat(self) -> ObjectStat:
        info = self.info()
        if info.type != pafs.FileType.File:
            raise storage_error(self, "read it", FileNotFoundError("no such object"))
        return ObjectStat(int(info.size or 0), int(info.mtime_ns or 0))

    @property
    def parts(self) -> tuple[str, ...]:
        """``("s3://bucket", *key parts)``: sorting by ``parts`` orders keys as ``sorted()`` orders local paths."""
        return (f"{self.uri.scheme}://{self.uri.bucket}", *[p for p in self.uri.key.split("/") if p])

    def entries(self) -> list[tuple[ObjectPath, bool]]:
        """(path, is a prefix) one level below, sorted by name: one listing, no request per entry (none when the
        prefix is absent)."""
        try:
            infos = self.fs.get_file_info(pafs.FileSelector(self.fs_path, allow_not_found=True, recursive=False))
        except (OSError, ValueError) as exc:
            raise storage_error(self, "list it", exc) from None
        return [
            (self / i.base_name, i.type == pafs.FileType.Directory)
            for i in sorted(infos, key=lambda i: i.base_name)
            if i.base_name
        ]

    def iterdir(self) -> Iterator[ObjectPath]:
        """The keys and prefixes one level below (one listing)."""
        for path, _ in self.entries():
            yield path

    def open_input(self) -> pa.NativeFile:
        """A random-access reader (Parquet footers and row groups are read by range)."""
        try:
            return self.fs.open_input_file(self.fs_path)
        except (OSError, ValueError) as exc:
            raise storage_error(self, "read it", exc) from None

    def read_bytes(self) -> bytes:
        try:
            with self.fs.open_input_stream(self.fs_path) as fh:
                return bytes(fh.read())
        except (OSError, ValueError) as exc:
            raise storage_error(self, "read it", exc) from None

    def read_text(self, encoding: str = "utf-8") -> str:
        return self.read_bytes().decode(encoding)

    def unlink(self, missing_ok: bool = False) -> None:
        try:
            self.fs.delete_file(self.fs_path)
        except FileNotFoundError:
            if not missing_ok:
                raise storage_error(self, "delete it", FileNotFoundError("no such object")) from None
        except (OSError, ValueError) as exc:
            raise storage_error(self, "delete it", exc) from None

    def mkdir(self, parents: bool = False, exist_ok: bool = False) -> None:
        """Nothing to do: a key prefix exists once an object is written under it."""

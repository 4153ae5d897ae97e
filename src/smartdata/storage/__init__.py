"""Object storage (``s3://``, ``gs://``) beside local paths, through ``pyarrow.fs``: URIs, filesystems and
credentials, path-like objects, atomic publication, locks."""

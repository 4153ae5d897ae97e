"""``smart dataset``: pipeline configs, the shard builder (plan, prefetch, build, manifest), executors,
geo-disjoint splits, info and previews."""

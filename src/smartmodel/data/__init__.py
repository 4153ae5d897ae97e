"""From shards to batches: the row-group index (``shard_index``), batch plans, the streamed loader
(``batch_stream``), samples and their contracts, dense targets, crop decoding, point normalisation, proposal slots,
imagery registration."""

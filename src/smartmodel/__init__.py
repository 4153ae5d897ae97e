"""smartmodel: everything that reads shards — dataset, SMART model, training, inference, evaluation,
baselines and prior export. Importing the package does not import torch; the model modules do."""

__version__ = "0.1.0"

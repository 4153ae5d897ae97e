"""Imagery registration: each area's (city, imagery source) offset of the aerial imagery against its HD map, as a
data step of any dataset.

``marking_correlation`` (one frame's evidence) → ``estimator`` (one offset per area, with its confidence) →
``registration_file`` (``registration.json`` beside the manifest) → ``crop_correction`` (what every reader applies);
``dataset_register`` runs it over a dataset (``smart dataset register``), ``before_after`` draws the check picture
of ``smart sat register``.
"""

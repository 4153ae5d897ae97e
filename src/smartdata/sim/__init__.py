"""A simulated world for offline runs: procedural cities with HD map, OSM and aerial imagery, and the
aerial-imagery renderer for real AV2 maps. Everything made here is labelled simulated."""

SIMULATED_LABEL = "simulated"

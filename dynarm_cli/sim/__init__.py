"""Physics engines. ``dart_sim`` is the only module that imports dartpy."""

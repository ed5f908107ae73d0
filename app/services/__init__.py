"""What the routes call: the work behind the REST resources (playback, validation, plans and
their sessions, the ankle trainer's playback), free of request parsing and answers' shapes
(:mod:`app.routes` parse, call one of these, and answer)."""

"""What the routes call: the work behind the REST resources, free of request parsing
(:mod:`app.routes` parse, call one of these, and answer): playback, validation, plans,
sessions (and a session's answer, trace and report), the ankle trainer's, runs, the
built-in demonstrations' answers, custom devices, accounts, the store's installation."""

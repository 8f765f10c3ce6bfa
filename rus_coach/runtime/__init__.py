"""How a process runs: its threads, its phase timer, its GL backend and the code version it records."""

"""Classroom mode: a class session that keeps a room on one frame of one run and asks
questions the run answers. model (codes, keys, the cursor, checks), truth (answers computed
from the run, grading), store (the interface; sqlitestore, redisstore), service (what the API
does), events (a worker's streams of a class)."""

"""RL Classroom's web app: FastAPI routes, streaming and pages around rl_core."""

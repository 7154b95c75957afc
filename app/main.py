"""The ASGI app: assembles routers; nothing else lives here."""

from fastapi import FastAPI

from app.routes import api, health

app = FastAPI(title="RL Classroom", version="0.1.0",
              description="Tabular reinforcement learning, step by step (Sutton & Barto 2-6).")
app.include_router(health.router)
app.include_router(api.router)

# One image for every HNE Lab process; the command picks the role (see docker-compose.yml).
FROM python:3.11-slim
WORKDIR /app
ENV PYTHONUNBUFFERED=1
COPY pyproject.toml README.md ./
COPY worker ./worker
COPY migrations ./migrations
COPY alembic.ini ./
COPY backend ./backend
RUN pip install --no-cache-dir "torch==2.13.0" && pip install --no-cache-dir .
ENTRYPOINT ["hne"]

# VesselMotion service image: the API (`vesselmotion serve`) and the workers (`celery`).
# docker-compose.yml runs both from this one image; the settings come from VM_* variables.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /app
RUN useradd --create-home --uid 1000 vesselmotion \
    && mkdir -p /data && chown vesselmotion /data

# Dependencies first, so that a code change does not reinstall them.
COPY pyproject.toml README.md ./
COPY backend ./backend
RUN pip install -e .

COPY alembic.ini ./
COPY migrations ./migrations
COPY frontend ./frontend

USER vesselmotion
ENV VM_DATA_DIR=/data
EXPOSE 8000
CMD ["vesselmotion", "serve", "--host", "0.0.0.0", "--port", "8000"]

"""The REST API: :func:`app.api.main.create_app` and the parts it is built from."""

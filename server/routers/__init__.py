"""The API's routers, one per area; `app.create_app` includes them all."""

# Placeholder: the deployment issue fills this with the app, PostgreSQL and a migration service.
services: {}

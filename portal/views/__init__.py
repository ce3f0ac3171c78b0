"""The portal's pages, one module each; every action calls the same service as the REST API."""

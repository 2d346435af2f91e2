"""Request and response bodies of the resource endpoints (berths, cameras, vessels,
sources, motions), with the examples shown in the OpenAPI schema."""

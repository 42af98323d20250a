"""An example coneqsa plugin (docs/extending.md walks through it): a scheduler and a stopping rule, found
by coneqsa through this package's entry points, and two methods built from them."""

__version__ = "0.1.0"

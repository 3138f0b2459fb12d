"""The ``tethernet`` command (:mod:`tethernet.cli`): composes the simulation library, the API and the worker."""

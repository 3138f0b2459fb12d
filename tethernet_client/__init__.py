"""A Python client of the tethernet service (httpx; sync and async), typed with the server's own response
models (:mod:`app.api.schemas`, pydantic only). It does not import ``sim``; numpy (for series) and pyarrow
(for results tables) are used when asked for.

    from tethernet_client import Client

    with Client("http://127.0.0.1:8000", api_key="tn_...") as tn:
        run = tn.wait(tn.submit({"bullets": {"speed": 12}}).id, progress=lambda s: print(s.progress))
        print(tn.metrics(run.id)["max_area"], tn.timeseries(run.id)["area"].max())
"""

from tethernet_client._calls import ApiError, NotSucceeded, Series
from tethernet_client.client import AsyncClient, Client

__all__ = ["ApiError", "AsyncClient", "Client", "NotSucceeded", "Series"]

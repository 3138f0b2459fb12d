"""The API under an open-loop load (locust, headless): ``tethernet serve --workers 2`` on PostgreSQL + Redis
and on the embedded default (SQLite files), today's code path (``BEFORE``, exported with ``git archive``)
beside this checkout's, in one command.

For ``POST /v1/simulations`` (the paper's baseline scenario) and for ``GET /v1/simulations/{id}`` of one run:

- the sustained rate: after one window of warm-up at the first rate, the offered rate is stepped up by a
  factor (one window each) until the rate achieved
  stops following it (below ``FOLLOW`` of it) or errors appear. The rate that fell behind is offered once more,
  after a window of warm-up, and the step-up goes on from it if it follows (``step_up_retried_at``; a pause of
  the shared machine's other work could end it before). The highest window that followed is the sustained
  rate, the next one's achieved rate is reported as ``saturated``;
- where a window fell behind, one more at the geometric midpoint between it and the last that followed (its
  achieved rate is the sustained one if it follows; ``midpoint_window``): the ladder's step alone moved the
  sustained figure by its factor (1.6x at ``small``) where a window fell behind once;
- then ``REPEATS`` windows at the sustained rate (its median achieved rate is reported) interleaved with
  ``REPEATS`` windows at half of it, whose latency p50/p99 (medians over the windows) are reported.

No worker runs: POSTs only queue. The check ``queued_messages == rows`` shows that every submission put one
message in the broker and nothing re-sent it (the reconciler runs in the workers; none runs here). The API
processes' CPU seconds per request and the load generator's are reported, to see which one saturated first;
``cpu_bound_estimate_per_s`` is the rate the API's CPU per request would allow on all of the machine's cores
(a figure that depends less than the others on what else the shared machine is running). Both APIs are started
together and measured in turn for each endpoint, so that a change in the machine's load weighs on both.

PostgreSQL: a database of its own on the shared server (``TETHERNET_BENCH_PG_ADMIN``), created and dropped
here. Redis: a ``redis-server`` of its own on a free port, stopped at the end.

What limited it at 445faf9 (py-spy on one API process under load, cProfile of ``submission.submit``; issue 13):
the API's own CPU, in Python: about 4.5 ms per POST and 3.2 ms per GET on the 2-core machine, of which FastAPI,
Starlette and uvicorn about 2 ms (an endpoint that touches nothing costs that), the scenario's validation with
the engine's checks about 0.4 ms, the ORM insert and commit about 1 ms, Celery's send_task about 0.7 ms (with
the embedded broker kombu's SQL transport looks its queue up and inserts with the ORM on every publish: about
half of a submission there). What paid then (today's path beside): the pool kept its connections (a connect,
and SQLite's PRAGMAs, for every request beyond 5 or 10 at once); the request's session and an open service's
access check on the event loop, not through the thread pool; uvloop and httptools (their share not measured
apart). Beyond the saturated rate, either path: some requests wait for a pooled connection until the database
timeout and fail, and the API needs seconds to drain its backlog after the load stops.

Second pass (against 9bf5631; py-spy under load, cProfile of the pieces, and in-process ASGI calls to compare
CPU per request; PostgreSQL + Redis). What paid, largest first:

- The submission's insert as a Core insert of the 22 columns it sets, compiled once (``submission._INSERT``).
  The ORM's names all 61 columns (NULL for the others), and beyond 50 parameters psycopg splits a statement's
  placeholders anew on every execution instead of caching it; ``insert(...).values(...)`` instead rebuilds and
  hashes the statement each time. Together about 1 ms of a POST's CPU.
- The GET of one run reads the 27 columns its answer needs (``queries.detail_row``, a statement built once):
  psycopg makes a description object for every column of every result: a quarter of the row's read in
  cProfile, about a tenth of a GET's CPU.
- Fewer round trips, which cost the API about 55 us of CPU each and the database server as much again: a
  pooled connection is pinged only after 1 s idle (``pool_pre_ping`` pinged on every checkout), and the GET
  and a submission without an ``Idempotency-Key`` run as single statements (no ``BEGIN``, ``COMMIT`` or
  ``ROLLBACK``; ``session.single_statements``). The database's CPU per GET went from 0.67 to 0.19 ms.
- POST and GET return their JSON serialized once (``app.api.responses``): FastAPI validated a returned model
  again against ``response_model``, and for a ``def`` route in a second trip through the thread pool.
- One session maker per engine instead of one per request; the GET closes its session in its own thread.
- The server pool is 15 connections per process instead of 30 (no slower here; with 30, two installations of
  ``--workers 2`` ran PostgreSQL's default 100 connections out, "too many clients").

Result here (small size, load average 6 to 11 from the other benchmarks), PostgreSQL + Redis in three runs:
API CPU per POST 6.1 -> 3.8, 5.2 -> 3.5 and 7.6 -> 4.1 ms (ratio 0.63, 0.67, 0.53), per GET 3.4 -> 2.2,
2.7 -> 1.8 and 4.6 -> 2.8 ms (0.65, 0.67, 0.61); the database's and the broker's per GET 0.67 -> 0.19,
0.56 -> 0.17 and 0.83 -> 0.23 ms. Embedded in two: 9.1 -> 5.2 and 8.6 -> 6.1 ms per POST, 2.5 -> 1.9 and
3.0 -> 2.0 ms per GET. The sustained rates move with the machine's load more than with the code (one
step-up pass: a window that falls behind once ends it). The aim needs the whole machine (two cores: API,
database, broker and load generator) at 5 ms of CPU per POST (400/s) and 1.3 ms per GET (1,500/s); this path
takes about 4.8 to 5.5 and 2.5 to 3.6 ms (the load generator 0.6 to 0.8 of them). What is left in the API:
FastAPI, Starlette and uvicorn (about 1 ms), the thread-pool trip of a ``def`` route (waking a thread and
handing it the GIL: about a sixth of a GET), Celery's send_task (about 0.3 ms), and with the embedded broker
kombu's ORM publish.

What did not pay, or was left out: orjson (the guard's parse and walk of the baseline body is 37 us of a POST,
orjson's parse 2 us: not worth a dependency; pydantic serializes the answers already); ``gc.freeze()`` after
start-up (no difference beyond the noise); caching verified API keys by default (a key revoked through one API
process would stay valid in the others for the cache's life, so it needs a shared revocation signal, which is a
round trip again; the twenty-fourth session made it a setting, off by default, below); caching finished runs or
an ETag (the benchmark reads a queued run, and a purge through another process would have to invalidate it);
publishing without Celery's send_task (about 0.3 ms, kombu's queue declaration check on every publish about 50 us
of it) or with a faster publish than kombu's ORM one for the embedded broker: both would be broker protocol
written here; turning uvicorn's access log off by default (the benchmark runs ``--log-level warning``, which skips it).

Fourteenth session (an AMD znver3, 2 cores; ``small`` size, single runs, which vary by up to 50 % between
invocations on this shared machine: the step-up ends at the first window that falls behind once):

- The load generator's garbage collector paused all its users at once, and the pauses were counted as the API's
  latency and capped the rate it offered. ``bench/_locustfile.py`` now turns it off. In one command against
  9bf5631, on the embedded default, the GET of one run was sustained at 1,626 instead of 1,053 requests/s, and
  the older API's p99 at half rate was 19 instead of 147 ms (the run before, with the collector on, and the run
  after, with it off).
- ``gc.freeze()`` in each API process after start-up was tried again, with the generator's collector off: a full
  collection of the ~200,000 objects of the start-up heap takes ~100 ms in process. One command against 62e8dbf
  (the same code without the freeze): the p99 at half rate was steadier (78-102 ms in every window) but the p50
  rose from 7.6-12.4 to 33-51 ms for POST and GET on both installations, the sustained rates within the noise.
  Left out.
- Where it stands, 62e8dbf in that command (load 0.05-4.0): PostgreSQL + Redis POST 403/s sustained (397 in
  the repeats), p50/p99 at half rate 11.0/31.5 ms; GET 967/s (832), 10.1/154 ms. Embedded: POST 265/s, GET
  1,006/s. Issue 13's aims: POST >= 400/s with p99 < 50 ms at half rate is met in this run on PostgreSQL +
  Redis, GET >= 1,500/s and its p99 are not (the GET's p99 windows are bimodal: 23 ms in one, 152-196 ms in four).

Fifteenth session (the same machine type; wrk, nghttp2's h2load and py-spy beside this benchmark):

- A security defect came first. ``tethernet serve`` on loopback with no key (``auto``) pinned itself to
  ``open`` at start-up, so the first key made left it open (a call without a key still listed every team's
  work). Fixed in 1cafcf2: it stays ``auto``. But then every call without a key asked the database whether a
  key existed, in the request's ORM session (``BEGIN``, the query, and a ``ROLLBACK`` when the session closed)
  and in a thread-pool trip of its own. The GET of one run (wrk, 6 connections, 2 API processes, PostgreSQL +
  Redis, one command with 4791d39) went from 1,097-1,134/s at 1.6 ms of API CPU each to 540-635/s at
  2.5-2.8 ms.
- What paid, in this order (the same command each time, against 4791d39, which had no check):
  - ``app.db.session.statement_connection``: the key's look-up, the existence check and the read of one run each
    run as one autocommit statement on a pooled Core connection of their own, outside the ORM session. In
    process, CPU per call: the existence check 410 -> 250 us, the read of one run 470 -> 300 us (raw psycopg
    takes 115 us for the same 27 columns). wrk: 898-1,024/s at 1.7-2.0 ms.
  - The existence check asked at most once a second per process (``app.api.auth.KEY_CHECK_INTERVAL``; asked
    again at once after a key is made or revoked through that process): 1,336-1,449/s at 1.23-1.31 ms, against
    927-1,123/s at 1.61-1.89 ms for 4791d39.
  - The thread pool of the plain ``def`` routes sized to 8 (``TETHERNET_API_THREADS``; anyio's default is 40):
    with 100 connections at once (wrk, 6 rounds in two commands) 4 threads gave 1,155-1,442/s at 1.21-1.51 ms,
    8 threads 1,264-1,299/s at 1.33-1.36 ms, against 832-1,144/s at 1.44-1.96 ms with 40; 2 and 12 were within
    the same noise. With a key on every call (two thread trips per GET), 100 connections, 3 rounds: 4 threads
    605-718/s (p99 302-319 ms), 8 threads 449-736/s (418-609 ms), 40 threads 433-628/s (411-623 ms). The
    benchmark runs below had 4 (fb64e22); the default is 8, which leaves room for a few slow requests.
- With a key on every call (``TETHERNET_AUTH=required``, the production case; wrk, 6 connections, 3 rounds in one
  command against 4791d39): 885-1,058/s at 1.66-1.89 ms of API CPU per GET, against 671-684/s at 2.33-2.35 ms
  (a third round of 4791d39 at 243/s). A verified key is not remembered between calls: a revoked key is refused
  from the next call on, in every process.
- ``sys.setswitchinterval(0.0005)`` in the API (a shorter wait for the interpreter lock) was tried: the same rate,
  p99 with 6 connections 14-68 ms against 11-16 ms. Left out.
- h2load as a second generator (``TETHERNET_BENCH_API_GENERATORS=locust,h2load``). It costs 0.2-0.4 ms of CPU per
  request, where locust costs 0.8-1.0 ms. Its clients are spread over 10 processes started 20 ms apart: one
  process starts every client at once, and their pacing stays in step. It offered 40 requests every 200 ms at
  200/s, and the p50 was 41 ms (4-6 ms with wrk at 1,400/s).
- Two runs of this benchmark (``small``, PostgreSQL + Redis, both generators, against 4791d39; load 1.0-2.5 in the
  first, 1.8-3.2 in the second):
  - GET sustained: 662-675/s (locust, h2load) against 420/s in the first run; 625-635/s against 410-416/s in
    the second (1.5-1.6x). The step-up's next window, at 1,073/s, fell behind in all four. API CPU per GET:
    0.62-0.88x of 4791d39's.
  - p99 at half rate: 19-56 ms (new), 15-57 ms (4791d39).
  - POST: 390-420/s in the first run and 257-265/s in the second, the same as 4791d39 in the same run (0.98-1.02x).
  - Both generators gave the same sustained rates: the API's CPU per request limits it, not the generator.
    Under these paced loads, with 130-200 connections, a GET takes 2.1-3.1 ms of API CPU. With wrk's 6
    connections, at saturation, it takes 1.2-1.3 ms.
  - Issue 13's aim of 1,500 GET/s is not met. POST's 400/s is met in the first run only.
- The embedded default in one run (``small``, both generators, against 4791d39, load 1.1-2.7): GET sustained
  975/s (locust) and 1,050/s (h2load) against 675/s for both (1.44x, 1.56x), at 0.59x and 0.78x of the API CPU
  per GET; POST 265 against 157/s (locust) and 244/s for both (h2load).
- Where a GET's time goes now (py-spy ``--gil`` on one API process at 300/s of h2load's paced load): it holds the
  interpreter lock for about 0.9 ms per request, spread thinly over the middleware stack and FastAPI's routing
  and dependencies (28 % of the samples in the app, of which 12 % in the read), uvicorn's send (7 %), the
  thread-pool handoff (Condition.notify, Queue.put: 10 %) and the JSON decode of the stored scenario (2 %). No
  single piece is left to take. The direction that remains is a GET with no thread at all: an asyncio driver for
  PostgreSQL (psycopg's AsyncConnection through SQLAlchemy's async engine), with the frozen-server bound of
  ``BoundedConnection`` carried over. Not attempted here.

Seventeenth session (the same machine type, faster that day: the default deployment's run 48 ms against 114 ms
the session before; ``small``, PostgreSQL + Redis, h2load):

- The code as it stood (the "today" side of the runs below, 02cec7e or d231f9e): GET of one run sustained
  1,624-1,735/s (1,072/s in the busier fifth run), POST 637-668/s (412/s), already above issue 13's 1,500 and 400
  on this day's machine. The p99 at half rate was not, for GET: 90-173 ms, at p50 9-11 ms; POST's 12-97 ms.
- Why (``gc.callbacks`` in the API processes under 850 GETs/s): each API process ran a full collection of its
  ~200,000 start-up objects every 3-4 s, 80-125 ms each, and every request that arrived meanwhile waited. Now
  ``tethernet serve`` settles its heap once started (``app.api.heap``: a collection, ``gc.freeze()``, young
  collections every 10,000 allocations instead of 700); no pause above 3 ms is left. (``gc.freeze()`` was tried in
  the fourteenth session with a rise of the p50 to 33-51 ms; not seen here, with h2load: p50 6-13 ms.)
- And two trips through the thread pool fewer: the settings' dependency ran there on every call of every route
  (``app.api.deps.get_settings_dep``, now a coroutine), and the lists of runs and campaigns and a campaign's status
  let FastAPI validate their returned model again there (now their JSON, as the GET and POST already did);
  ``tests/service/test_thread_trips.py`` counts them.
- With the heap settled, four runs of this benchmark (load 1.1-3.4; three against d231f9e, which had the
  settings' trip gone already, one against 02cec7e): GET sustained **2,677, 1,075, 1,075 and 2,750/s** against
  1,624-1,703/s, p99 at half rate **31, 14, 10 and 24 ms** against 90-147 ms; POST sustained **1,075, 420, 668 and
  968/s** against 637-668/s, p99 at half rate **25, 14, 12 and 21 ms** against 12-97 ms. The API's CPU per GET in
  the repeated windows 0.67-1.13 ms (new) against 0.90-1.11 (today), per POST 1.78-2.61 against 1.83-2.36 ms.
- The step-up ends at the first window that falls behind once, and two of the four runs ended the new tree's GET
  at 1,718/s (its step-up windows took 1.5-1.7 ms of API CPU per GET, against 0.9-1.1 in the other runs: the
  shared machine's other work lands on whichever tree is measured). At fixed rates instead (three rounds of 5 s
  windows, both trees alternating, ``_h2load`` directly): at 1,718/s the new tree followed in all three rounds with
  p99 33-43 ms, today's in two of three with p99 108-351 ms; at 2,749/s both fell behind in one round of three.
- The same fixed-rate check once the heap was settled at start-up, as committed (the machine busier, 0.9-1.35 ms
  of API CPU per GET): at 850/s p99 20-22 ms against 144-338 ms; at 1,300/s the new tree followed in all three
  rounds (p99 39-83 ms), the one before in one (268-587 ms).
- The step-up now offers the rate that fell behind once more (above). A fifth run with it, on a busier machine
  (load 2.6-4.0; the API's CPU per GET 1.67-1.75 ms in both trees, against 0.7-1.1 before): today's GET step-up
  was retried at 1,074/s and went on to 1,072/s, the new one's was retried at 1,718/s and fell behind again
  (1,521/s); GET sustained 1,072 (today) and 1,064/s (new), p99 at half rate 173 and 36 ms; POST 412 and 420/s,
  p99 15 and 13 ms.
- So on this machine, that day, issue 13's API aims hold with the change on PostgreSQL + Redis: >= 400 POST/s,
  >= 1,500 GET/s (in two of five step-ups, and at fixed rates in every round, when the machine was not busier),
  p99 < 50 ms at half rate in every run.
- Embedded (one run, against 02cec7e): GET 1,075 -> 2,737/s, p99 at half rate 13 -> 58 ms (at 538 and 1,368/s),
  POST 263 -> 410/s, p99 13 -> 27 ms (at 131 and 205/s).

Twenty-second session (an AMD znver5, 2 cores; ``small``, h2load, against 1f4ad04, load 0.6-4.5 over the run):
the read of one run and the API key's look-ups are made on the event loop for a SQLite file (``app.api.reads``;
busy timeout 0 there, a thread when the file is locked). One API process first, h2load with 6 connections, 10,000
GETs, three rounds alternating: 1.14-1.37 ms of API CPU per GET with the read in a thread, 0.47-0.63 ms on the
loop; on PostgreSQL a sync read on the loop (measured only, not kept: a frozen server would stop the loop) gave
1.16-1.31 -> 0.70-0.94 ms, the thread trip's share there. In this benchmark:

- embedded: GET sustained **1,560 -> 2,250/s** (1.44x; repeats 1,468 -> 2,239/s), API CPU per GET 1.36 -> 0.97
  ms (0.72x), p99 at half rate 34 -> 27 ms; POST (unchanged code) 214 -> 300/s, 8.58 -> 8.54 ms per POST;
- PostgreSQL + Redis (the same code in both trees): GET 1,520 and 1,605/s, 1.34 and 1.32 ms of API CPU per GET,
  p99 at half rate 39 and 41 ms; POST 416 and 590/s, p99 23 and 20 ms. Issue 13's three API aims held on this
  day's machine for both trees. A GET with no thread on PostgreSQL needs an asyncio driver, which the
  twenty-third session measured and left out: it saves 110-155 us of CPU per read, about a tenth of a GET's,
  less than the sync read on the loop above (``app/api/reads.py``'s docstring has the figures).
- The list of runs (``GET /v1/simulations?limit=20``, 31 queued runs, the same one-process set-up, 3,000 requests,
  three rounds): 5.4-6.3 ms of API CPU per page with the route in a thread, 2.4-5.0 ms with the same route made
  ``async`` (its ORM session read on the loop; measured only). A page and its count hold the loop for milliseconds
  there, which every other request would wait out; not kept.

Twenty-fourth session (``TETHERNET_BENCH_API_AUTH=required``: both trees require keys and every request sends
one; ``small``, h2load, PostgreSQL + Redis unless said, load 0.5-5.0 over the runs):

- The GET of one run with a key made two trips through the thread pool (the key's look-up, then the read), now
  one: the key and the run are read on one pooled connection (then ``app.api.auth.Caller.read``), the key still
  looked up on every call. Against 0b0f872 in one command: GET sustained **675 -> 1,062/s** (1.57x), API CPU per
  GET 2.39 -> 1.73 ms (0.72x), p99 at half rate 22 -> 20 ms; POST (unchanged code) 332 and 301/s, 4.7 and 5.8 ms.
  Embedded: GET 1,958 -> 2,152/s, 1.38 -> 1.14 ms (0.82x); POST 128 and 164/s.
- ``TETHERNET_KEY_CACHE_SECONDS`` (off by default): a process trusts a key it found for that long. One API
  process, h2load with 6 connections, 10,000 GETs, three rounds alternating, one command: API CPU per GET
  **open 1.19-1.24 ms, with a key 1.54-1.65 ms, with a key and a 1 s cache 1.17-1.32 ms**: the key costs about
  30 % of a GET, the cache takes it back. In this benchmark against 4c2d3f9 (the one-trip GET, no cache), cache
  1 s: POST 420 -> 541/s, 4.5 -> 3.5 ms of API CPU (0.77x; the POST's own key look-up is gone), GET 1,073 and
  1,069/s at 2.10 -> 1.83 ms (0.87x), CPU-bound on that run's busier machine (load 5.0 at its end). With keys
  required and no cache, issue 13's GET aim (1,500/s) was not reached on this day's machine; the open service's
  figures of the twenty-second session were not re-measured in the same command.
- Then every other route of the work (the POST, the lists, a campaign's pages, cancels, exports) looks the key up
  in its own thread, on its session (``Caller.access_in``), instead of a trip and a connection of their own
  before it. One API process, h2load with 6 connections, rounds alternating, one command each (open / a key
  before / a key now): POST (3,000 each, 5 rounds, twice) 3.24 / 4.07 / 3.28 and 2.74 / 3.69 / 3.18 ms of API CPU,
  0.81x and 0.86x; the list of runs (``?limit=20``, one stored run, 2,000 each) 3.97 / 5.02 / 4.96 ms (3 rounds)
  and 4.26 / 5.13 / 4.51 ms (5 rounds, 0.88x). In this benchmark against 0b0f872 (the session's start) with keys
  required, no cache: GET **850 -> 1,322/s** (1.56x), 2.55 -> 1.61 ms of API CPU (0.63x), p99 at half rate 39 ->
  32 ms; POST 420 and 418/s at 4.24 and 4.68 ms, p99 25 and 37 ms (one run each: the POST's gain seen in one
  process is within this benchmark's run-to-run spread for the POST, 4.2-5.8 ms with the same code).

Twenty-fifth session (keys required, ``small``, h2load, PostgreSQL + Redis, against d3b4623): the GET of one run
reads the key and the run in one statement (``app.services.keys.beside_key``: the run's read joined to the key's
look-up; ``app.api.auth.Caller.read_row``), one round trip instead of two. One API process, h2load with 6
connections, 10,000 GETs, 5 rounds alternating: **1.48 -> 1.30 ms** of API CPU per GET (medians; 0.88x). In this
benchmark, two runs: GET sustained 1,054 -> 2,175/s and 1,654 -> 1,671/s, API CPU per GET 1.63 -> 0.88 and 1.35
-> 1.19 ms (0.54x, 0.88x: the first run's baseline on a busier machine), the database's 0.22 -> 0.11 and 0.20 ->
0.15 ms, p99 at half rate 19 -> 37 ms (at 527 and 1,088/s, half of each tree's own rate) and 62 -> 31 ms (load
0.3-4.1). With keys required and no key cache, issue 13's
GET aim (1,500/s) was met in both runs by this tree, and in the second by d3b4623 too: this day's machine was faster
than the twenty-fourth session's. The POST (the same code in both trees) read 416 -> 392 and 647 -> 381/s, 4.71 ->
5.01 and 4.13 -> 4.50 ms of API CPU. That looked like a bias against the tree measured second (the server
flushing and vacuuming the first tree's rows in the second's windows), so the same command ran this tree against
itself (``TETHERNET_BENCH_API_BEFORE=HEAD``): POST 520 and 525/s, 3.83 and 3.95 ms; GET 1,671 and 1,656/s, 1.24
and 1.43 ms. No bias shown; the spread of one run of the same code is up to 15 % in API CPU, so a ratio of one
run within that says nothing, and the one-process alternating rounds above are the GET's measurement.

Then the list of runs (``GET /v1/simulations?limit=20``, 31 queued runs, what the dashboard polls), one API process,
h2load with 6 connections, 2,000 pages, 5 rounds alternating against cb2bacb: **embedded 3.95 -> 2.04 ms** of API
CPU per page (0.52x), **PostgreSQL + Redis with a key 4.24 -> 2.62 ms** (0.62x). Three changes, each measured the
same way against the one before: a page reads the 21 columns its items show instead of whole rows (62, the
scenario's JSON among them; 8.68 -> 5.96 ms embedded, 0.69x, on a busier machine), the 60 filters validated by
pydantic in one call instead of FastAPI's field-by-field reading (``app.api.query_model``; 4.56 -> 3.43 ms, 0.75x),
and the embedded files' URLs resolved once per data directory instead of at each of a request's two to seven asks
(``app.core.config``; the embedded GET of one run 0.66 -> 0.53 ms, 0.80x).

Both sessions' work against 0b0f872 (the twenty-fourth session's start), keys required, in this benchmark, two
runs 1.5 h after the ones above, when the machine gave every request about twice the CPU of the morning's runs (load
1.0-3.3, nothing else in this container: the host): GET sustained 639 -> 819/s and 612 -> 675/s, API CPU per GET
3.22 -> 2.59 and 3.26 -> 2.57 ms (0.80x, 0.79x), p99 at half rate 34 -> 47 and 40 -> 31 ms; POST 244 -> 327/s and
263 -> 255/s, 8.31 -> 7.16 and 8.36 -> 6.83 ms (0.86x, 0.82x). Issue 13's aims are not met on the machine of that
hour by either tree; the same-command ratios are this benchmark's figure, the rates are the hour's.

Size: ``TETHERNET_BENCH_API_SIZE`` = ``small`` (about 3 min per mode), ``default`` (about 5 min per mode)
or ``full``; ``TETHERNET_BENCH_API_MODES`` = ``pg``, ``embedded`` or ``pg,embedded`` (default both).
``TETHERNET_BENCH_API_BEFORE`` names the revision compared against, ``TETHERNET_BENCH_API_WORKERS`` the API processes,
``TETHERNET_BENCH_API_GENERATORS`` the load generators (``locust``, the default, and/or ``h2load``, Debian's
``nghttp2-client``; with both, each one's figures are under its name), ``TETHERNET_BENCH_API_AUTH`` = ``open`` (the
default) or ``required`` (:data:`AUTH`), ``TETHERNET_BENCH_API_KEY_CACHE`` the key cache of both trees [s].
"""

from __future__ import annotations

import json
import math
import os
import shutil
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import numpy as np

from bench._stack import PG_ADMIN_URL, ROOT, RedisServer, Service, export_tree, http, postgres_database

BEFORE = os.environ.get("TETHERNET_BENCH_API_BEFORE", "9bf5631")
"""main before the second pass on the API's hot path (issue 13): uvloop, httptools and the kept pool in."""
API_WORKERS = int(os.environ.get("TETHERNET_BENCH_API_WORKERS", "2"))
FOLLOW = 0.9
"""A window follows its offered rate when it achieves at least this fraction of it, without errors [-]."""
SIZES = {
    #          first rate, factor, step window, warm-up, repeat window, repeats
    "small": (40.0, 1.6, 2.5, 0.5, 3.0, 5),
    "default": (40.0, 1.4, 3.0, 0.7, 4.0, 5),
    "full": (40.0, 1.25, 5.0, 1.0, 8.0, 5),
}
MAX_RATE = 6000.0
NEW_DEPENDENCIES = ("uvloop", "httptools")
"""Modules the service extra added since 445faf9 (uvicorn picks them up when installed): hidden from today's
tree when its ``pyproject.toml`` does not name them (it was installed without them)."""
LOCUSTFILE = Path(__file__).with_name("_locustfile.py")
SCENARIO = ROOT / "examples" / "paper-baseline.json"
USER_RATE = 5.0
"""Requests per second of one simulated user, in both generators (``bench/_locustfile.py``) [1/s]."""
AUTH = os.environ.get("TETHERNET_BENCH_API_AUTH", "open")
"""``open``: the service as installed by default, without keys (``auto`` mode, no key made); ``required``: both
trees with ``TETHERNET_AUTH=required`` and one team's key (``tethernet keys create``) sent with every request, as
a production installation runs."""
if AUTH not in ("open", "required"):
    raise SystemExit(f"TETHERNET_BENCH_API_AUTH must be open or required, not {AUTH!r}")
KEY_CACHE = os.environ.get("TETHERNET_BENCH_API_KEY_CACHE", "")
"""``TETHERNET_KEY_CACHE_SECONDS`` of both trees when set (a tree older than the setting ignores it) [s]."""
GENERATORS = [g.strip() for g in os.environ.get("TETHERNET_BENCH_API_GENERATORS", "locust").split(",") if g.strip()]
"""The load generators to measure with, in turn: ``locust`` (Python, about 0.6-0.8 ms of CPU per request on
this 2-core machine, taken from the cores the API runs on) and ``h2load`` (nghttp2's, in C, Debian's
``nghttp2-client``: tens of microseconds per request), so that the API's own rate is seen apart from its
generator's share of the machine."""


def _cpu_seconds(group: int) -> float:
    """User + system CPU time of every live process in process group ``group`` [s]."""
    return sum(cpu for pgrp, cpu in _processes().values() if pgrp == group)


def _processes(pids: set[int] | None = None) -> dict[int, tuple[int, float]]:
    """``pid: (process group, user + system CPU time [s])`` of the live processes (of ``pids``)."""
    tick = os.sysconf("SC_CLK_TCK")
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or (pids is not None and int(entry.name) not in pids):
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        found[int(entry.name)] = (int(fields[2]), (int(fields[11]) + int(fields[12])) / tick)
    return found


def _server_cpu(database_url: str | None, redis_pid: int | None) -> dict[int, float]:
    """CPU time [s] of the PostgreSQL backends serving ``database_url`` and of our redis-server, by pid."""
    pids = {redis_pid} if redis_pid else set()
    if database_url and database_url.startswith("postgresql"):
        import psycopg

        name = database_url.rsplit("/", 1)[1]
        with psycopg.connect(PG_ADMIN_URL, autocommit=True) as admin:
            pids |= {row[0] for row in admin.execute("SELECT pid FROM pg_stat_activity WHERE datname = %s",
                                                     (name,))}
    return {pid: cpu for pid, (_group, cpu) in _processes(pids).items()}


class _CpuUse:
    """CPU used from its making to :meth:`per_request`: the API's process group, the database's and broker's
    processes (``servers``), and this process's children (the load generator)."""

    def __init__(self, api_group: int, servers):
        self.api_group, self.servers = api_group, servers
        self.api = _cpu_seconds(api_group)
        self.server = servers()
        self.started = time.perf_counter()
        self.children = os.times()

    def per_request(self, windows: list[dict]) -> dict:
        after = os.times()
        requests = sum(w["ok"] + w["errors"] for w in windows) or 1
        return {
            "api_cpu_ms_per_request": (_cpu_seconds(self.api_group) - self.api) * 1e3 / requests,
            "database_and_broker_cpu_ms_per_request": sum(  # backends that came and went are not counted
                cpu - self.server.get(pid, 0.0) for pid, cpu in self.servers().items()) * 1e3 / requests,
            "load_cpu_ms_per_request": (after.children_user + after.children_system - self.children.children_user
                                        - self.children.children_system) * 1e3 / requests,
            "wall_s": time.perf_counter() - self.started,
        }


def _locust(base: str, kind: str, target: str, rates: list[float], window: float, warmup: float,
            api_group: int, adaptive: bool, servers=lambda: {}, key: str = "") -> tuple[list[dict], dict]:
    """One locust run of ``len(rates)`` windows; the windows' figures and the CPU used on both sides."""
    with tempfile.TemporaryDirectory(prefix="tethernet-load-") as tmp:
        out = Path(tmp) / "load.json"
        env = dict(os.environ, TETHERNET_LOAD_KIND=kind, TETHERNET_LOAD_TARGET=target,
                   TETHERNET_LOAD_RATES=",".join(f"{r:.1f}" for r in rates), TETHERNET_LOAD_WINDOW=str(window),
                   TETHERNET_LOAD_WARMUP=str(warmup), TETHERNET_LOAD_ADAPTIVE="1" if adaptive else "0",
                   TETHERNET_LOAD_OUT=str(out), TETHERNET_LOAD_USER_RATE=str(USER_RATE), TETHERNET_LOAD_KEY=key,
                   PYTHONUNBUFFERED="1")
        used = _CpuUse(api_group, servers)
        subprocess.run([sys.executable, "-m", "locust", "-f", str(LOCUSTFILE), "--headless", "--host", base,
                        "--only-summary", "--loglevel", "ERROR", "--exit-code-on-error", "0"],
                       env=env, cwd=tmp, check=True, capture_output=True, timeout=window * len(rates) + 60)
        windows = [_figures(w["rate"], w["sent"], sorted(w["latencies_ms"]), w["errors"], w["errors_sample"],
                            window - warmup) for w in json.loads(out.read_text())]
    return windows, used.per_request(windows)


H2LOAD_PROCESSES = 10
"""h2load processes per window, started ``1 / (USER_RATE * H2LOAD_PROCESSES)`` s apart: one process starts all of
its clients at once and their pacing timers stay in step, so a single process offered its load in bursts of
every client at once (40 requests every 200 ms at 200/s: p50 41 ms against 4-6 ms with wrk at 1,400/s)."""


def _h2load(base: str, kind: str, target: str, rates: list[float], window: float, warmup: float,
            api_group: int, adaptive: bool, servers=lambda: {}, key: str = "") -> tuple[list[dict], dict]:
    """The windows of :func:`_locust`, offered by h2load instead (HTTP/1.1): as many clients as locust's users
    (``rate / USER_RATE``), each at ``USER_RATE`` requests per second (``--rps``), spread over
    :data:`H2LOAD_PROCESSES` staggered processes; a client sends its next request when its pace says so or,
    behind it, as soon as its answer is in, as a locust user does. Every request's start and duration come from
    h2load's ``--log-file``; those started in the first ``warmup`` s of a window or after it are not counted."""
    windows: list[dict] = []
    used = _CpuUse(api_group, servers)
    url = f"{base}/v1/simulations" + (f"/{target}" if kind == "get" else "")
    body = ["-d", str(SCENARIO), "-H", "content-type: application/json"] if kind == "post" else []
    if key:
        body += ["-H", f"authorization: Bearer {key}"]
    for index, rate in enumerate(rates):
        clients = max(1, math.ceil(rate / USER_RATE))  # as bench/_locustfile.py's users
        shares = [len(range(i, clients, H2LOAD_PROCESSES)) for i in range(min(clients, H2LOAD_PROCESSES))]
        with tempfile.TemporaryDirectory(prefix="tethernet-h2load-") as tmp:
            logs = [Path(tmp) / f"requests-{i}.tsv" for i in range(len(shares))]
            begun = time.time()
            running = []
            for i, share in enumerate(shares):
                running.append(subprocess.Popen(
                    ["h2load", "--h1", "-c", str(share), "--rps", f"{rate / clients:.4f}", "-D",
                     f"{round(window * 1000)}ms", *body, "--log-file", str(logs[i]), url],
                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
                time.sleep(1.0 / (USER_RATE * len(shares)))
            for process in running:
                if process.wait(timeout=window + 60) != 0:
                    raise RuntimeError(f"h2load exited with {process.returncode}")
            requests = [line.split("\t") for log in logs for line in log.read_text().splitlines() if line.strip()]
        counted_from, counted_to = (begun + warmup) * 1e6, (begun + window) * 1e6
        latencies, errors = [], 0
        for start_us, status, duration_us in (r[:3] for r in requests):
            if not counted_from <= float(start_us) < counted_to:
                continue
            if 200 <= int(status) < 300:
                latencies.append(float(duration_us) / 1e3)
            else:
                errors += 1
        sample = [f"{errors} answers not 2xx or not received"] if errors else []
        windows.append(_figures(rate, len(latencies) + errors, sorted(latencies), errors, sample, window - warmup))
        if adaptive and index >= 1 and not _follows(windows[-1]):
            break
    return windows, used.per_request(windows)


def _figures(rate: float, sent: int, latencies_ms: list[float], errors: int, errors_sample: list[str],
             counted_s: float) -> dict:
    """One window's figures, from either generator: ``achieved`` is the rate requests were sent at (users not
    held up by their answers keep the offered pace), p50 and p99 of the answered ones (``latencies_ms``
    sorted)."""
    return {"rate": rate, "sent": sent, "counted_s": counted_s, "achieved": sent / counted_s,
            "ok": len(latencies_ms), "errors": errors, "errors_sample": errors_sample,
            "p50_ms": _quantile(latencies_ms, 0.50), "p99_ms": _quantile(latencies_ms, 0.99)}


def _quantile(ordered: list[float], q: float) -> float | None:
    """The ``q`` quantile of the latencies, one of them (numpy's ``nearest``), or None without any."""
    return float(np.quantile(ordered, q, method="nearest")) if ordered else None


def _wait_idle(group: int, base: str, timeout: float = 120.0) -> None:
    """Until the API's processes use less than a tenth of a core and answer a request within 0.2 s
    (requests queued beyond the saturated window are answered, or fail, after the load generator stopped)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        before = _cpu_seconds(group)
        time.sleep(0.5)
        if _cpu_seconds(group) - before >= 0.05:
            continue
        started = time.monotonic()
        try:
            http("GET", f"{base}/v1/materials")
        except OSError:
            continue
        if time.monotonic() - started < 0.2:
            return


def _median(values: list) -> float | None:
    present = [v for v in values if v is not None]
    return statistics.median(present) if present else None


def _ratio(new, today) -> float | None:
    return new / today if new is not None and today else None


def _follows(window: dict) -> bool:
    return window["errors"] == 0 and window["achieved"] >= FOLLOW * window["rate"]


def measure(service: Service, kind: str, target: str, size: str, servers=lambda: {}, generator: str = "locust",
            key: str = "") -> dict:
    load = {"locust": _locust, "h2load": _h2load}[generator]
    first, factor, window, warmup, repeat_window, repeats = SIZES[size]
    rates = []
    rate = first
    while rate <= MAX_RATE:
        rates.append(rate)
        rate *= factor
    group = service.processes["api"][0].pid

    def step_up(offered: list[float]) -> tuple[list[dict], dict]:
        steps, cpu = load(service.base, kind, target, [first, *offered], window, warmup, group, adaptive=True,
                          servers=servers, key=key)
        _wait_idle(group, service.base)  # the backlog of the saturated window is still being answered
        return [w for w in steps[1:] if w["ok"] + w["errors"] > 0], cpu  # the first window warms the server up

    ran, step_cpu = step_up(rates)
    followed = [w for w in ran if _follows(w)]
    retried_from = None
    if len(followed) < len(ran):
        # The step-up ends at the first window that falls behind once, which a pause of the shared machine's
        # other work can cause: that rate is offered once more, and the step-up goes on if it follows.
        retried_from = ran[len(followed)]["rate"]
        again, _ = step_up([r for r in rates if r >= retried_from])
        kept = [w for w in again if _follows(w)]
        if kept:
            ran, followed = followed + again, followed + kept
    beyond = ran[len(followed)] if len(followed) < len(ran) else None
    midpoint = None
    if followed and beyond is not None:
        # One window halfway (geometrically) between the last rate followed and the one that fell behind: a
        # rate that fell behind once moved the sustained figure by a whole step of the ladder (1.6x at small).
        midpoint_rate = followed[-1]["rate"] * math.sqrt(factor)
        probe, _ = step_up([midpoint_rate])
        midpoint = probe[0] if probe else None
        if midpoint is not None and _follows(midpoint):
            followed = followed + [midpoint]
    top = followed[-1] if followed else ran[0]
    sustained = top["achieved"]
    half = sustained / 2
    plan = [sustained, half] * repeats
    repeated, repeat_cpu = load(service.base, kind, target, plan, repeat_window, warmup, group, adaptive=False,
                                servers=servers, key=key)
    at_rate = [w for w in repeated[0::2]]
    at_half = [w for w in repeated[1::2]]
    return {
        "sustained_per_s": sustained,
        "saturated_window": None if beyond is None else {k: beyond[k] for k in ("rate", "achieved", "errors",
                                                                                  "p50_ms", "p99_ms")},
        "steps": [{k: w[k] for k in ("rate", "achieved", "errors", "p50_ms", "p99_ms")} for w in ran],
        "step_up_retried_at": retried_from,
        "midpoint_window": None if midpoint is None else {k: midpoint[k] for k in ("rate", "achieved", "errors",
                                                                                   "p50_ms", "p99_ms")},
        "step_cpu": step_cpu,
        "repeat_at_sustained_achieved_per_s": statistics.median(w["achieved"] for w in at_rate),
        "errors_sample": [e for w in [*ran, *repeated] for e in w["errors_sample"]][:5],
        "repeat_at_sustained_errors": sum(w["errors"] for w in at_rate),
        "half_rate_per_s": half,
        "half_p50_ms": _median([w["p50_ms"] for w in at_half]),
        "half_p99_ms": _median([w["p99_ms"] for w in at_half]),
        "half_p99_ms_each": [w["p99_ms"] for w in at_half],
        "half_errors": sum(w["errors"] for w in at_half),
        "repeats": repeats,
        "repeat_cpu": repeat_cpu,
        "cpu_bound_estimate_per_s": (os.cpu_count() or 1) * 1e3 / repeat_cpu["api_cpu_ms_per_request"],
    }


def _rows(database_url: str) -> int:
    from sqlalchemy import create_engine, text

    engine = create_engine(database_url)
    try:
        with engine.connect() as connection:
            return connection.execute(text("SELECT count(*) FROM simulations")).scalar_one()
    finally:
        engine.dispose()


def _queued_messages(broker_url: str, queue: str) -> int:
    if broker_url.startswith("redis://"):
        import redis

        client = redis.Redis.from_url(broker_url)
        try:
            return client.llen(queue)
        finally:
            client.close()
    path = broker_url.split(":///", 1)[1]
    with sqlite3.connect(path) as connection:
        return connection.execute(
            "SELECT count(*) FROM kombu_message m JOIN kombu_queue q ON m.queue_id = q.id WHERE q.name = ?",
            (queue,)).fetchone()[0]


def _hide(modules: tuple[str, ...]) -> Path:
    """A directory to put first on PYTHONPATH in which importing each of ``modules`` fails."""
    folder = Path(tempfile.mkdtemp(prefix="tethernet-hide-"))
    for name in modules:
        (folder / f"{name}.py").write_text(f"raise ImportError('{name} is not in this installation')\n")
    return folder


@contextmanager
def installation(tree: Path, mode: str, redis: RedisServer | None, hidden: Path | None = None) -> Iterator[dict]:
    """The API of ``tree`` (``API_WORKERS`` processes) on a fresh installation, idle until measured: its
    service, the id of one stored run, its database and broker URLs and its queue."""
    queue = f"bench-api-{uuid.uuid4().hex[:8]}"
    env = {"TETHERNET_QUEUE": queue, "TETHERNET_AUTH": "required" if AUTH == "required" else "auto"}
    if KEY_CACHE:
        env["TETHERNET_KEY_CACHE_SECONDS"] = KEY_CACHE
    if hidden is not None:
        env["PYTHONPATH"] = str(hidden)
    with ExitStack() as servers:
        url = None
        if mode == "postgres_redis":
            url = servers.enter_context(postgres_database())
            env.update(TETHERNET_DATABASE_URL=url, TETHERNET_BROKER_URL=redis.url)
        service = servers.enter_context(Service(tree, env=env))
        service.migrate()
        key = service.command_output("keys", "create", "--team", "bench").strip() if AUTH == "required" else ""
        service.start_api(workers=API_WORKERS)
        scenario = json.loads(SCENARIO.read_text())
        files = service.data_dir
        authorization = {"Authorization": f"Bearer {key}"} if key else {}
        yield {
            "service": service,
            "key": key,
            "target": http("POST", f"{service.base}/v1/simulations", scenario, authorization)["id"],
            "database_url": url or f"sqlite:///{files / 'tethernet.sqlite'}",
            "broker_url": env.get("TETHERNET_BROKER_URL") or f"sqla+sqlite:///{files / 'broker.sqlite'}",
            "queue": queue,
            "servers": (lambda: _server_cpu(url, redis.process.pid)) if url else (lambda: {}),
        }


def bench_mode(mode: str, before: Path, hidden: Path, size: str, redis: RedisServer | None) -> dict:
    """Today's API and this checkout's, both started (idle when not measured), measured in turn for each
    generator and endpoint, so that a change of the machine's load between them weighs on both alike. With one
    generator its figures are the mode's; with several, each generator's are under its name."""
    with ExitStack() as stack:
        trees = {"today": stack.enter_context(installation(before, mode, redis, hidden)),
                 "new": stack.enter_context(installation(ROOT, mode, redis))}
        by_generator: dict = {}
        for generator in GENERATORS:
            results: dict = {name: {} for name in trees}
            for kind in ("post", "get"):
                for name, it in trees.items():
                    results[name][kind] = measure(it["service"], kind, it["target"] if kind == "get" else "", size,
                                                  it["servers"], generator, it["key"])
            by_generator[generator] = results
        for name, it in trees.items():
            rows = _rows(it["database_url"])
            queued = _queued_messages(it["broker_url"], it["queue"])
            for results in by_generator.values():
                results[name].update(rows=rows, queued_messages=queued, one_message_per_row=queued == rows)
    reports = {}
    for generator, results in by_generator.items():
        today, new = results["today"], results["new"]
        ratios = {}
        for kind in ("post", "get"):
            ratios[f"{kind}_sustained"] = _ratio(new[kind]["sustained_per_s"], today[kind]["sustained_per_s"])
            ratios[f"{kind}_half_p99"] = _ratio(new[kind]["half_p99_ms"], today[kind]["half_p99_ms"])
            ratios[f"{kind}_api_cpu_per_request"] = _ratio(new[kind]["repeat_cpu"]["api_cpu_ms_per_request"],
                                                           today[kind]["repeat_cpu"]["api_cpu_ms_per_request"])
        reports[generator] = {"generator": generator, "today": today, "new": new, "ratio_new_over_today": ratios}
    return reports[GENERATORS[0]] if len(reports) == 1 else reports


def main() -> dict:
    size = os.environ.get("TETHERNET_BENCH_API_SIZE", "default")
    modes = [m.strip() for m in os.environ.get("TETHERNET_BENCH_API_MODES", "pg,embedded").split(",") if m.strip()]
    if "h2load" in GENERATORS and shutil.which("h2load") is None:
        raise SystemExit("TETHERNET_BENCH_API_GENERATORS names h2load, which is not installed "
                         "(Debian: apt-get install nghttp2-client)")
    report: dict = {"size": size, "api_workers": API_WORKERS, "before": BEFORE, "cpu_count": os.cpu_count(),
                    "generators": GENERATORS, "auth": AUTH, "key_cache_seconds": KEY_CACHE or None,
                    "load_average_start": os.getloadavg(), "aims": {"post_per_s": 400, "get_per_s": 1500,
                                                                    "p99_ms_at_half_rate": 50}}
    before = export_tree(BEFORE)
    declared = (before / "pyproject.toml").read_text()
    hidden = _hide(tuple(name for name in NEW_DEPENDENCIES if f'"{name}' not in declared))
    redis_server = RedisServer() if "pg" in modes else None
    try:
        for mode in modes:
            name = "postgres_redis" if mode == "pg" else "embedded"
            try:
                report[name] = bench_mode(name, before, hidden, size, redis_server)
            except Exception as error:  # the other mode's figures are still reported
                report[name] = {"error": f"{type(error).__name__}: {error}"}
            report[name]["load_average_after"] = os.getloadavg()
            print(json.dumps({name: report[name]}, default=str), file=sys.stderr, flush=True)
    finally:
        if redis_server:
            redis_server.close()
        shutil.rmtree(before, ignore_errors=True)
        shutil.rmtree(hidden, ignore_errors=True)
    report["load_average_end"] = os.getloadavg()
    return report


if __name__ == "__main__":
    print(json.dumps(main(), indent=2, default=str))

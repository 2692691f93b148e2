"""The numeric limits of swarmspec, in one place.

Limits of the input keep absurd missions cheap and every later stage safe from deep
recursion (docs/diagnostics.md lists them with the diagnostic each one raises, its text read
from here); the others bound a search, an analysis or a listing.
Standard library only, and nothing from swarmspec: every module may import it.
"""

MAX_FILE_BYTES = 4 * 1024 * 1024
"""Largest mission read from a file or analysed as text (E009, exit code 2 for a file)."""

MAX_LSP_MESSAGE_BYTES = 6 * MAX_FILE_BYTES + 64 * 1024
"""Largest Content-Length the language server accepts: a `didOpen` or `didChange` carries a
whole document as a JSON string, where a byte may take up to 6 (a control character is
escaped as `\\u0001`; a non-ASCII character, 2 to 4 bytes in UTF-8, takes 6 or 12 as
`\\uXXXX` escapes, never more than 6 per byte it had), plus the envelope. Anything larger is
refused with a ParseError before a byte of it is buffered (a Content-Length of 5e9 was read
into memory at once, and killed the server)."""

MAX_LSP_HEADER_BYTES = 8 * 1024
"""Longest header block (the lines before a message's body) the language server buffers."""

MAX_LSP_SAVE_CHECKS = 2
"""Save-time checks (abstraction and synthesis, a process each) the language server runs at
once; the others wait, the document saved last first. Eight run at once on 8 large open
documents held every worker and left a small document without diagnostics for 109 s."""

MAX_LSP_HEAVY_REQUESTS = 4
"""Requests whose work grows with the map (hovers) the language server works on at once, on
threads of their own (the others wait; other requests are answered meanwhile)."""

MAX_HOVER_CELLS = 100_000
"""Most cells of a region a hover examines one by one (for its bounds, obstacles and first
cells); a larger region's hover gives its size and says it was not examined (a region of a
whole 1000 x 1000 map took seconds)."""

MAX_READ_WAIT = 10.0
"""Seconds a pipe, FIFO or device may take to send a whole mission before it is refused."""

MAX_SUGGESTIONS = 200
"""Most distinct unknown names given a "did you mean" hint in one file (each hint compares
the name with every declared one)."""

MAX_TOKENS = 30_000
"""Most words and symbols a mission may hold outside its map (E011): the parser takes some
20 microseconds for each, so this keeps `lint` within a second or two; map rows are one
token however large."""

MAX_ERRORS = 25
"""Most syntax errors reported for one file before the parser stops recovering."""

MAX_NESTING = 100
"""Deepest formula or region-expression nesting accepted (parentheses and operators, E005)."""

MAX_EXPANDED_NESTING = 2 * MAX_NESTING
"""Deepest formula accepted once defines are expanded (later stages recurse over it, E005)."""

MAX_EXPANDED_SIZE = 10_000
"""Most operators and atoms one assumption or guarantee may have once its defines are
expanded (E214). Checked before expanding, in time linear in the file: doubling defines
(`define d2 = d1 & d1`...) grow exponentially, and every later stage walks the expansion."""

MAX_DEFINE_DEPTH = 50
"""Longest chain of defines using defines (or regions using regions, E213)."""

MAX_CELLS = 1024 * 1024
"""Largest grid accepted, columns x rows (E306)."""

MIN_CELL_SIZE = 0.001
MAX_CELL_SIZE = 1000.0
"""The cell sizes accepted, in metres (E309): every length of a mission is compared with the
cell, so these bound the numbers the geometry and the QP see."""

MAX_FORMATION_EXTENT = 10
"""Farthest a robot's disc may reach from the centroid, in cells (E410): the abstraction
tests every cell a formation's bounding box covers, (2 x extent + 1)^2 of them."""

MAX_GAME_STATES = 2**22
"""Largest game synthesis is asked to solve (E215), in abstract states: free cells x
formations. Chosen by measurement (docs/performance.md): 1024 x 1024 x 3 (2.7 million
states) peaks at 843 MB and takes about a minute, so this keeps `check` under about 1.4 GB."""

BYTES_PER_GAME_STATE = 320
"""Peak memory of synthesis per abstract state, measured at 1024 x 1024 x 3, for the
estimate E215 gives."""

SECONDS_PER_GAME_STATE = 23e-6
"""Wall time of `check` per abstract state, measured the same way (60.7 s for 2.7 million)."""

MAX_INPUT_VALUES = 4096
"""Most values one input may have (E215): the strategy's decision tables branch on every
value. Measured: 10,000 values spend 6.4 s extracting the strategy, 30,000 spend 19 s."""

MAX_SIMULATED_VALUATIONS = 4096
"""Most input valuations `simulate` accepts: the simulator and its environments list the
admissible valuations at every abstract step. Measured: 2^12 valuations simulate 20 s in
3.3 s, 2^14 in 26 s, 2^16 did not finish in 300 s (synthesis keeps inputs symbolic and is
not limited by this)."""

MAX_SIMULATION_STEPS = 1_000_000
"""Most integration steps one `swarmspec simulate` run takes (--duration / --dt): the
record keeps every step's positions and velocities."""

MAX_TRUTH_TABLE_ATOMS = 12
"""Most atoms lint enumerates a truth table over; a larger guarantee is not checked."""

MAX_GRID_POINTS = 1000
"""Most points a campaign's --perturb grid may have (checked on the product of the keys'
level counts, before the grid is expanded)."""

MAX_CAMPAIGN_RUNS = 1_000_000
"""Most runs one campaign may plan: missions x grid points x --runs, checked before any run
is planned (3 keys x 1000 levels, or --runs 1e6 on a grid, ran out of memory planning)."""

MAX_RECORD_LINE_BYTES = 1024 * 1024
"""Longest line `--resume` reads from a campaign's runs.jsonl (a run's line is about 1 kB):
a longer one is damage, refused before it is held in memory."""

MAX_SCHEDULER_WAIT = 10.0
"""Seconds a Dask scheduler may take to accept the connection, to answer the handshake, and
to name itself, each: Client's own timeout covers only the TCP connect."""

MAX_IN_FLIGHT_PER_WORKER = 4
"""Runs a campaign keeps submitted per Dask worker; the rest wait on the client (a million
futures at once would load the scheduler with all of them)."""

MAX_START_CELLS = 64
"""W707 asks whether the start meets every liveness guarantee only for starts this small."""

MAX_SEARCHED_SETTLE_TIME = 120.0
"""Longest settle_time the settle-time explanation tries: every try simulates the move for
that long, at the QP's step (a fuzzed mission at 0.0009 m/s needed 963 s, and `check` took 96 s)."""

MAX_FIX_SEARCH_SECONDS = 30.0
"""Wall time `check` spends on one search for a settle_time or max_speed that fixes moves
dropped as too slow; past it the explanation says the search stopped (a 25-robot move is a
second of simulation, and the search asks every worst start about ten times)."""

MAX_GOAL_VALUATIONS = 4096
"""A goal is evaluated once per valuation of the inputs it mentions, up to this many."""

MAX_MAP_COLUMNS = 40
"""Widest map `play` draws (beyond, the state is still named)."""

MAX_LISTED = 32
"""Input valuations `play` lists per turn; beyond, type them as NAME=VALUE ..."""

MAX_FINDINGS_PER_CHECK = 25
"""Findings the monitor reports per check before it only counts them."""

MAX_MINIMIZED = 64
"""Up to this many assumptions an E610 or W711 message names a minimal set (one game per
assumption); beyond, all of them."""

MAX_PROBLEMS = 10
"""Most problems one scenario file's error lists."""

MAX_JSON_DEPTH = 32
"""Deepest nesting of lists and objects read (a scenario needs 4): checked before parsing,
as the C parser's recursion is only bounded by the interpreter's limit, which the TuLiP back
end raises."""

PLAY_LIMIT = 100_000
"""Steps after which the counter-play's `unroll` gives up (a lasso is always found well
before on real maps)."""

MAX_STORE_FINGERPRINTS = 256
"""Fingerprints the feasibility store keeps; the least recently written go first."""
MAX_STORE_BYTES = 256 * 2**20
"""And at most this much on disk in all, for the store (a 16 x 16 map's answers take
about 1 MB)."""
MAX_STORE_ENTRIES = 200_000
"""Answers kept per section of a fingerprint (about 20 MB); past that, new ones are not
saved."""
MAX_STORE_SECTION_BYTES = 64 * 2**20
"""Largest section file of the feasibility store read back (MAX_STORE_ENTRIES take about
20 MB): a larger one is damage, ignored unread."""

MAX_SEPARATION_STATES = 200_000
"""The largest DFTS (states) the assumption checks (E610, W711) run on: 0.3 s on the
256 x 256 benchmark map."""

EXPLICIT_LIMIT = 2_000
"""The bdd back end cross-checks against the explicit game when DFTS states x input
valuations^2 (the explicit game's size) is at most this; above, the BDD path alone decides."""

EXPLICIT_MAX = 20_000_000
"""`--backend explicit` refuses games larger than this (states x valuations^2): it would need
gigabytes (the explicit game stores several integers per triple)."""

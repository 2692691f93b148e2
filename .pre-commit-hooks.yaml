# pre-commit hooks (https://pre-commit.com) for .swarm missions. In a repository's
# .pre-commit-config.yaml:
#
#   - repo: <this repository's URL>
#     rev: <a tag or commit>
#     hooks:
#       - id: swarmspec-lint
#       - id: swarmspec-fmt
#
# pre-commit then installs swarmspec into a virtual environment of its own (omega, a
# dependency, builds only with setuptools < 70: set PIP_CONSTRAINT to this repository's
# constraints.txt if that build fails). The *-system hooks run the swarmspec already on
# PATH instead. See docs/editors.md.

- id: swarmspec-lint
  name: swarmspec lint
  description: Report every problem of the .swarm missions; fails on errors (warnings pass).
  entry: swarmspec lint
  language: python
  files: \.swarm$

- id: swarmspec-fmt
  name: swarmspec fmt --check
  description: Fail when a .swarm mission is not laid out the canonical way (`swarmspec fmt FILE` fixes it).
  entry: swarmspec fmt --check
  language: python
  files: \.swarm$

- id: swarmspec-lint-system
  name: swarmspec lint (installed)
  description: swarmspec-lint, with the swarmspec found on PATH.
  entry: swarmspec lint
  language: system
  files: \.swarm$

- id: swarmspec-fmt-system
  name: swarmspec fmt --check (installed)
  description: swarmspec-fmt, with the swarmspec found on PATH.
  entry: swarmspec fmt --check
  language: system
  files: \.swarm$

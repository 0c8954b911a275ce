# The documentation site: `make docs` (mkdocs build --strict into site/, which is not committed).
site_name: mjworm
site_description: Worm-like crawling robots on MuJoCo, and a reproduction of Kräml & Behn
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

hooks:
  - docs_hooks.py  # the API reference: reST roles (:func:`x`) shown as plain code

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            merge_init_into_class: true

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

nav:
  - Overview: index.md
  - Model and conventions: model.md
  - Time steps: timestep.md
  - Reproducing the paper: paper.md
  - Gait transition: transition.md
  - Gait ranking: ranking.md
  - Coulomb friction: friction.md
  - Planar worms and snakes: planar.md
  - Parameter sweeps: sweeps.md
  - dm-control suite: suite.md
  - Learning environments: learning.md
  - Videos: video.md
  - Live viewer: viewer.md
  - Speed: speed.md
  - Errors and long runs: errors.md
  - Command line: cli.md
  - Design decisions: DESIGN.md
  - API reference:
      - api/index.md
      - Suite and environments: api/suite.md
      - Runs and scenarios: api/sim.md
      - Numerics: api/core.md
      - Engines: api/engines.md
      - Video, plots and viewer: api/viz.md
      - Errors: api/errors.md

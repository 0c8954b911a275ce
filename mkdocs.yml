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
  - Parameter sweeps: sweeps.md
  - dm-control suite: suite.md
  - Learning environments: learning.md
  - Videos: video.md
  - Live viewer: viewer.md
  - Speed: speed.md
  - Errors and long runs: errors.md
  - Command line: cli.md
  - Design decisions: DESIGN.md

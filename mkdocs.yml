# The documentation site: `make docs` writes the generated reference (scripts/gen_reference.py), then builds site/
# with --strict, offline (no web fonts, no plugin that fetches at build or view time).
site_name: workbench
site_description: Offline, log-driven data and adaptation workbench for preference-aligned terrain navigation
docs_dir: docs
site_dir: site
use_directory_urls: false  # site/index.html and every page open from the file system, without a server
strict: true
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
  nav:
    omitted_files: warn
    not_found: warn
extra:
  generator: false  # no "Made with Material" footer link
theme:
  name: material
  font: false  # no Google fonts: the site is built and read offline
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            show_if_no_docstring: false  # every public name has one (tests/docs/test_api.py)
            show_attribute_values: false  # a preset table is data, not documentation
            filters: ["!^_"]
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
nav:
  - Home: index.md
  - Tutorials:
      - tutorials/index.md
      - Your own robot's logs: tutorials/own-robot.md
      - Train and adapt: tutorials/train-adapt.md
      - Reading a review: tutorials/review.md
      - The paper's tables and trail: tutorials/paper.md
      - Scaling out with Ray: tutorials/ray.md
  - Using the workbench from Python: python.md
  - Commands:
      - commands/index.md
      - simulate: commands/simulate.md
      - inspect: commands/inspect.md
      - ingest: commands/ingest.md
      - Your own robot: guide/own-robot.md
      - Many recordings, many machines: guide/many-recordings.md
      - merge: commands/merge.md
      - info: commands/info.md
      - train: commands/train.md
      - adapt: commands/adapt.md
      - label: commands/label.md
      - export: commands/export.md
      - Review in rerun: review.md
      - "Closed-loop evaluation: Tables I and II": evaluation/tables.md
      - "The long trail: Q3": evaluation/trail.md
  - Reference:
      - Command line: reference/cli.md
      - Configuration: reference/config.md
      - Formats: reference/formats.md
      - Exit codes and errors: reference/errors.md
      - Sample recordings: recordings.md
  - Python API:
      - api/index.md
      - workbench: api/workbench.md
      - ros: api/ros.md
      - sim: api/sim.md
      - ingest: api/ingest.md
      - datasets: api/datasets.md
      - models: api/models.md
      - adapt: api/adapt.md
      - plan: api/plan.md
      - evaluate: api/evaluate.md
      - export: api/export.md
      - viz: api/viz.md
      - executors: api/executors.md
      - cli: api/cli.md
  - Design:
      - Layout: design/layout.md
      - Deviations from the paper: design/deviations.md
      - Determinism: design/determinism.md
      - Benchmarks: benchmarks.md

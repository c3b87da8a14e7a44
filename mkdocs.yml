# The documentation site: `make docs` builds it into site/ (warnings are errors); tests/test_docs.py runs
# every code block of these pages and of README.md.
site_name: kr5sim
site_description: A MuJoCo testbed for robot manipulation through inverse kinematics on the KUKA KR5 Arc
docs_dir: docs
site_dir: site
strict: true
not_in_nav: |
  img/sweep/report.md
theme:
  name: material
  features: [navigation.sections, navigation.top, content.code.copy, toc.follow]
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc: {permalink: true}
  - pymdownx.superfences
  - pymdownx.highlight
validation:
  nav: {omitted_files: warn, not_found: warn, absolute_links: warn}
  links: {not_found: warn, anchors: warn, absolute_links: warn, unrecognized_links: warn}
plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_root_heading: true
            show_source: false
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            heading_level: 3
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - Command line: guide/cli.md
      - Python: guide/python.md
      - Model and KUKA conventions: guide/model.md
      - Inverse kinematics: guide/ik.md
      - Paths and planners: guide/paths.md
      - PTP moves, obstacles and feasible timing: guide/motion.md
      - KRL programs: guide/krl.md
      - The paper reproduced: guide/paper.md
      - Simulation: guide/simulation.md
      - Controllers in the loop: guide/controllers.md
      - Plants and the testbed's tables: guide/plants.md
      - ISO 9283 and path deviation: guide/iso9283.md
      - Sweeps: guide/sweeps.md
      - Videos, plots, comparisons, viewer, reports: guide/outputs.md
      - Testing your own method: guide/testing.md
      - Reliability: guide/reliability.md
      - Performance: guide/performance.md
  - API reference:
      - Overview: api/index.md
      - kinematics: api/kinematics.md
      - geometry: api/geometry.md
      - planning: api/planning.md
      - sim: api/sim.md
      - experiment: api/experiment.md
      - krl: api/krl.md
      - viz: api/viz.md
      - app: api/app.md
      - testing: api/testing.md
      - errors: api/errors.md
  - Development:
      - Tests: development.md
      - Layout: layout.md
      - Model facts and sources: model-facts.md

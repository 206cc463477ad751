# The docs site: `mkdocs build --strict` (scripts/test.sh, stage docs) writes site/; open
# site/index.html. The Python API is read from the built module's stubs (CTRFORCE_PYTHON_DIR,
# default the Release tree's build/test/python); the CLI reference runs the built CLI
# (CTRFORCE_CLI, default build/test/ctrforce) through scripts/mkdocs_hooks.py.
site_name: ctrforce
site_description: Shape and contact-force estimation for concentric tube robots
docs_dir: docs
site_dir: site
use_directory_urls: false   # the built site opens from site/index.html without a server
strict: true
theme:
  name: material
  features: [navigation.sections, navigation.top, content.code.copy, search.highlight]
  palette:
    scheme: default
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.snippets:          # C++ examples included from the files the tests compile
      base_path: [.]
      check_paths: true
hooks:
  - scripts/mkdocs_hooks.py
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [!ENV [CTRFORCE_PYTHON_DIR, build/test/python]]
          options:
            allow_inspection: false   # the stubs describe the compiled core
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            members_order: alphabetical
            docstring_style: google
            filters: ["!^_"]
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - From a tracker log to forces and shapes: tutorials/tracker-log.md
      - From a new robot to a calibrated one: tutorials/calibration.md
      - Live with PLUS and 3D Slicer: tutorials/live.md
      - "A design study: where to put sensors": tutorials/design-study.md
  - How-to guides:
      - Tuning the estimator: how-to/tuning.md
      - Adding a sensor: how-to/sensors.md
      - Reading error bars and identifiability: how-to/error-bars.md
      - Units and frames: how-to/units-frames.md
      - A robot file from a tube drawing: how-to/robot-file.md
      - Shapes and equilibria: how-to/shapes.md
      - Using the C++ library: how-to/cpp.md
      - Building a portable wheel: how-to/wheel.md
  - Reference:
      - Command line: reference/cli.md
      - File formats: reference/file-formats.md
      - Options: options.md
      - Python API: reference/python.md
      - Source layout: reference/layout.md
  - Explanation:
      - The models (Cosserat, PCS, PCC): explanation/models.md
      - The estimators (KPCS and the iekf): explanation/estimators.md
      - Elastic stability: explanation/stability.md
      - Calibration: explanation/calibration.md
      - What estimates can and cannot tell: explanation/limits.md
      - The paper, reproduced: explanation/paper.md
      - Conventions and design notes: design.md

site_name: gvf-transfer
site_description: Sim-to-real transfer of predictive knowledge (general value functions) on robots
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy

nav:
  - Overview: index.md
  - Getting started: getting-started.md
  - Sim-to-real transfer: transfer.md
  - Results: results.md
  - Calibration: calibration.md
  - Predictions that act: control.md
  - Experiments and configs: experiments-and-configs.md
  - Simulator: simulator.md
  - Robot logs: robot-logs.md
  - Live: live.md
  - Scale-out and reliability: scale-out.md
  - Benchmarks: benchmarks.md
  - The library: library.md
  - Layout: layout.md
  - API reference:
      - api/index.md
      - irobot.logs: api/irobot-logs.md
      - irobot.oi.commands: api/irobot-oi-commands.md
      - irobot.actions: api/irobot-actions.md
      - sim.simulation: api/sim-simulation.md
      - sim.config: api/sim-config.md
      - gvf.learners: api/gvf-learners.md
      - gvf.features: api/gvf-features.md
      - gvf.topology: api/gvf-topology.md
      - gvf.mixture: api/gvf-mixture.md
      - gvf.evaluation: api/gvf-evaluation.md
      - gvf.policies: api/gvf-policies.md
      - gvf.advisers: api/gvf-advisers.md

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            show_source: false
            docstring_style: google
            docstring_options:
              # The docstrings give types in the signatures, not in "Args:" (and some entries name two parameters,
              # e.g. "low, high:"), so these two checks would only warn.
              warn_missing_types: false
              warn_unknown_params: false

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
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

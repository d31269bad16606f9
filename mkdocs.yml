site_name: neuromanip
site_description: Neural-network learning and control of robot hands and arms — three papers reproduced, side by side with their numbers.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: teal
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.details
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            filters: ["!^_"]
            heading_level: 2
nav:
  - Home: index.md
  - Install: install.md
  - Reproduce: reproduce.md
  - Studies:
      - "Reach (seed 001, I)": studies/reach.md
      - "Prune (seed 001, II)": studies/prune.md
      - "Project (seed 001, III)": studies/project.md
      - "Grasp (seed 000)": studies/grasp.md
      - "SMA hand (seed 002)": studies/sma.md
      - "Camera (seed 002)": studies/camera.md
      - "Telemanipulation study (seed 002)": studies/tele.md
  - Telemanipulation: telemanipulation.md
  - Design and deviations: design.md
  - Performance: performance.md
  - API reference:
      - Overview: api/index.md
      - Environments: api/envs.md
      - Simulation: api/sim.md
      - Networks and RL: api/learners.md
      - Analysis: api/analysis.md
      - Control and vision: api/control.md
      - Studies and runs: api/studies.md

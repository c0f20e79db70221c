site_name: planshape
site_description: Plan-based reward shaping for reinforcement learning
docs_dir: docs
theme:
  name: mkdocs
# Strict builds (`mkdocs build --strict`) turn every warning below into an error.
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn
nav:
  - User guide:
      - Home: index.md
      - Your own environment in 20 minutes: tutorial.md
      - Shaping a new environment: shaping-a-new-environment.md
      - The flag-collection maze: flag-maze.md
      - Choosing a planner: planners.md
      - PDDL features: pddl-features.md
      - Episode-dependent problems: episode-problems.md
      - Using planshape with Stable-Baselines3: sb3.md
      - Reproducing the paper: reproduction.md
      - Reproduction report: reproduction/report.md
      - Scaling out (Ray): scaling-out.md
      - Knowledge revision: knowledge-revision.md
      - What planshape guarantees: guarantees.md
  - Studies:
      - Overview: studies/index.md
      - MiniGrid DoorKey: studies/doorkey.md
      - MiniGrid UnlockPickup: studies/unlockpickup.md
      - Taxi-v4: studies/taxi.md
  - API reference:
      - Overview: api/index.md
      - planshape: api/planshape.md
      - planshape.planning: api/planning.md
      - planshape.potentials: api/potentials.md
      - planshape.wrappers: api/wrappers.md
      - planshape.envs: api/envs.md
      - planshape.agents: api/agents.md
      - planshape.experiments: api/experiments.md
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]

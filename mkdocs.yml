site_name: fsi
site_description: Rigid and flexible particles carried by 2D Stokes flow (FEniCSx, gmsh)
docs_dir: docs
site_dir: site
theme:
  name: mkdocs
nav:
  - Home: index.md
  - Architecture: architecture.md
  - Design: design.md
  - Case format: case-format.md
  - Studies: studies.md
  - Paper reproduction: paper-reproduction.md
  - Flexible fibre: flexible-fibre.md
  - Coupling stability: coupling-stability.md
  - Suspensions: suspensions.md
  - Three dimensions: three-d.md
  - Performance: performance.md
  - Verification: verification.md
  - API:
      - fsi: api/index.md
      - fsi.geometry: api/geometry.md
      - fsi.physics: api/physics.md
      - geometries: api/geometries.md
      - fsi.config: api/config.md
      - fsi.runtime: api/runtime.md
      - fsi.mesh: api/mesh.md
      - fsi.fluid: api/fluid.md
      - fsi.solid: api/solid.md
      - fsi.particles: api/particles.md
      - fsi.coupling: api/coupling.md
      - fsi.simulation: api/simulation.md
      - fsi.io: api/io.md
      - fsi.analysis: api/analysis.md
      - fsi.app: api/app.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            heading_level: 2

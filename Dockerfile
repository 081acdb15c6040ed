# fsi on the official FEniCSx image. Not built by CI (no Docker engine there);
# the tested route is the pinned pip environment of the Makefile.
FROM dolfinx/dolfinx:v0.11.0
RUN apt-get update && apt-get install -y --no-install-recommends libglu1-mesa libxcursor1 \
        libxinerama1 libxft2 && rm -rf /var/lib/apt/lists/*
WORKDIR /work
COPY . /work/fsi-src
RUN pip install --no-cache-dir gmsh==4.15.2 pyvista==0.49.3 matplotlib==3.11.2 pytest==9.2.0 \
    && pip install --no-cache-dir --no-deps -e /work/fsi-src
ENV OMP_NUM_THREADS=1
CMD ["fsi", "--help"]

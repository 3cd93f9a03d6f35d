#!/bin/sh
# Regenerates the HOOFR data files of this folder from training_images.txt (needs the
# opencv-doc package and a built `adequa`). Both steps are deterministic: rerunning reproduces
# the files bit for bit.
#   ADEQUA=build/adequa algorithms/hoofr/data/make_data.sh
set -e
here=$(dirname "$0")
ADEQUA=${ADEQUA:-build/adequa}
"$ADEQUA" hoofr learn-pairs --list "$here/training_images.txt" --out "$here/hoofr_pairs.json"
"$ADEQUA" hoofr train-vocabulary --list "$here/training_images.txt" --pairs "$here/hoofr_pairs.json" \
  --k 10 --depth 4 --seed 1 --augment --out "$here/hoofr_vocabulary.bin"

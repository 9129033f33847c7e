#!/usr/bin/env bash
# Lays out shufa's runtime files under DEST as the image holds them (docker/Dockerfile copies
# DEST/ to / in its runtime stage; docker/verify-runtime.sh copies them into a chroot):
#   /usr/local/bin/        shufa-server, shufa-armsim, shufa (debug info stripped),
#                          shufa-entrypoint, shufa-healthcheck
#   /opt/shufa/web/        the browser UI
#   /opt/shufa/assets/     arms/, models/ (stroke order), styles/ (kai-mean, kai-bold), samples/
#   /opt/shufa/data/       the default stroke classifier, its report, the corpus data set it was
#                          trained on (the base of retraining), the stroke type names
# usage: stage-runtime.sh SOURCE_DIR BUILD_DIR DEST
set -euo pipefail
if (($# != 3)); then
  echo "usage: stage-runtime.sh SOURCE_DIR BUILD_DIR DEST" >&2
  exit 2
fi
src=$1 build=$2 dest=$3

install -d "$dest/usr/local/bin" "$dest/opt/shufa/assets" "$dest/opt/shufa/data"
for binary in server/shufa-server tools/armsim/shufa-armsim tools/shufa; do
  install -m 0755 "$build/$binary" "$dest/usr/local/bin/"
  strip --strip-debug "$dest/usr/local/bin/$(basename "$binary")"
done
install -m 0755 "$src/docker/entrypoint.sh" "$dest/usr/local/bin/shufa-entrypoint"
install -m 0755 "$src/docker/healthcheck.sh" "$dest/usr/local/bin/shufa-healthcheck"
rm -rf "$dest/opt/shufa/web"
cp -r "$src/web" "$dest/opt/shufa/web"
for folder in arms models styles samples; do
  rm -rf "$dest/opt/shufa/assets/$folder"
  cp -r "$src/assets/$folder" "$dest/opt/shufa/assets/$folder"
done
for file in stroke-classifier.model stroke-classifier.bin stroke-order.bin stroke-classifier.json stroke-dataset.json stroke-types.tsv; do
  install -m 0644 "$build/data/$file" "$dest/opt/shufa/data/"
done
# Read-only for the service user: it writes only to its data volume.
chmod -R a+rX,go-w "$dest/opt/shufa"

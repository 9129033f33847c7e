#!/usr/bin/env node
// Writes cnchar-order's stroke type names as TSV: character \t name,name,...
// usage: export-stroke-types.js NODE_MODULES OUT.tsv
'use strict';
const fs = require('fs');
const path = require('path');
const [nodeModulesArg, outFile] = process.argv.slice(2);
const nodeModules = nodeModulesArg && path.resolve(nodeModulesArg);
if (!nodeModulesArg || !outFile) {
  console.error('usage: export-stroke-types.js NODE_MODULES OUT.tsv');
  process.exit(2);
}
const cnchar = require(path.join(nodeModules, 'cnchar'));
cnchar.use(require(path.join(nodeModules, 'cnchar-order')));
const dataDir = path.join(nodeModules, 'hanzi-writer-data');
const chars = fs.readdirSync(dataDir)
  .filter((f) => f.endsWith('.json') && [...f.slice(0, -5)].length === 1)
  .map((f) => f.slice(0, -5));
const lines = [];
for (const ch of chars) {
  const names = cnchar.stroke(ch, 'order', 'name')[0];
  if (Array.isArray(names) && names.length && names.every((n) => typeof n === 'string' && n)) {
    lines.push(`${ch}\t${names.join(',')}`);
  }
}
lines.sort();
fs.writeFileSync(outFile + '.tmp', lines.join('\n') + '\n');
fs.renameSync(outFile + '.tmp', outFile);

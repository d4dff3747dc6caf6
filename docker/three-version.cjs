// Prints the three.js version to install in the image: from package-lock.json, else package.json,
// else the fallback given as the first argument. Used by docker/Dockerfile (the "web" stage).
const fs = require('fs');
const read = (f) => { try { return JSON.parse(fs.readFileSync(f, 'utf8')); } catch { return null; } };
const lock = read('package-lock.json');
const pkg = read('package.json');
const spec = (lock && lock.packages && lock.packages['node_modules/three'] && lock.packages['node_modules/three'].version)
  || (pkg && ((pkg.dependencies || {}).three || (pkg.devDependencies || {}).three))
  || process.argv[2];
process.stdout.write(String(spec).trim());

// The Dockerfile lint of the test command: node docker/lint.mjs [DOCKERFILE...]
// npm's dockerfile-utils (the validator of the Dockerfile language server) with every check it
// has set to an error, then the rules campos's image keeps (docs: README, "Deployment"):
// no "# syntax=" line (BuildKit would go online for it), base images taken from ARGs, and in
// the final image a user that is not root, VOLUME /data, EXPOSE 8080 and a HEALTHCHECK.
// Exits 1 with a line per problem.
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import { validate, ValidationSeverity } from 'dockerfile-utils';

const here = path.dirname(fileURLToPath(import.meta.url));
const files = process.argv.length > 2 ? process.argv.slice(2) : [path.join(here, 'Dockerfile')];
const error = ValidationSeverity.ERROR;
const settings = {
  deprecatedMaintainer: error, directiveCasing: error, emptyContinuationLine: error,
  instructionCasing: error, instructionCmdMultiple: error, instructionEntrypointMultiple: error,
  instructionHealthcheckMultiple: error, instructionJSONInSingleQuotes: error,
  instructionWorkdirRelative: error,
};

// The instructions of each stage, continuation lines joined.
function stages(text) {
  const out = [];
  let current = null;
  const logical = text.replace(/\\\r?\n/g, ' ').split(/\r?\n/);
  logical.forEach((line, i) => {
    const m = /^\s*([A-Za-z]+)\s*(.*)$/.exec(line);
    if (!m || line.trimStart().startsWith('#')) return;
    const instruction = m[1].toUpperCase();
    if (instruction === 'FROM') {
      current = { from: m[2], name: (/\bAS\s+(\S+)/i.exec(m[2]) || [])[1], lines: [], line: i + 1 };
      out.push(current);
    } else if (current) {
      current.lines.push({ instruction, args: m[2].trim() });
    }
  });
  return out;
}

let problems = 0;
for (const file of files) {
  const text = readFileSync(file, 'utf8');
  const report = (line, message) => {
    console.log(`${file}:${line}: ${message}`);
    problems += 1;
  };
  for (const d of validate(text, settings)) {
    report(d.range.start.line + 1, `${d.message} (dockerfile-utils ${d.code ?? ''})`.trim());
  }
  text.split(/\r?\n/).forEach((line, i) => {
    if (/^#\s*syntax\s*=/i.test(line)) report(i + 1, 'a "# syntax=" line makes BuildKit go online');
  });
  const all = stages(text);
  if (all.length === 0) {
    report(1, 'no FROM');
    continue;
  }
  const names = new Set(all.map((s) => s.name).filter(Boolean));
  for (const s of all) {
    const image = s.from.split(/\s+/).filter((w) => !w.startsWith('--'))[0];
    if (!image.startsWith('${') && !names.has(image)) {
      report(s.line, `FROM ${image}: take base images from an ARG, so a local base works too`);
    }
  }
  // The final image: the last stage, and the stages it is made FROM, nearest first.
  const chain = [];
  for (let s = all[all.length - 1]; s; ) {
    chain.push(s);
    const image = s.from.split(/\s+/).filter((w) => !w.startsWith('--'))[0];
    s = all.find((t) => t.name === image && !chain.includes(t));
  }
  const last = (instruction) => {
    for (const s of chain) {
      const found = s.lines.filter((l) => l.instruction === instruction);
      if (found.length > 0) return found[found.length - 1].args;
    }
    return undefined;
  };
  const finalLine = all[all.length - 1].line;
  const user = last('USER');
  if (!user || /^(root|0)(:|$)/.test(user)) report(finalLine, 'the final image runs as root');
  if (!/(^|\s|")\/data("|\s|$|])/.test(last('VOLUME') ?? '')) report(finalLine, 'no VOLUME /data');
  if (!/(^|\s)8080(\/tcp)?(\s|$)/.test(last('EXPOSE') ?? '')) report(finalLine, 'no EXPOSE 8080');
  const health = last('HEALTHCHECK');
  if (!health || /^NONE$/i.test(health)) report(finalLine, 'the final image has no HEALTHCHECK');
}
if (problems > 0) {
  console.log(`docker lint: ${problems} problem(s)`);
  process.exit(1);
}
console.log(`docker lint: ${files.join(', ')}: no problems`);

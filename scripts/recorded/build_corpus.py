#!/usr/bin/env python3
"""Build the recorded-NGSIM CommonRoad corpus under validation/recorded/.

Standard library only (xml.etree, hashlib, csv, ...); `git` is needed only for
the optional `fetch` step.

Usage
-----
    # 1. (optional) extract the upstream blobs listed in inputs.tsv from local
    #    git mirrors (<mirror-root>/<owner>+<name>/repo, as made by a
    #    `git clone --mirror`) into a blob directory, named <git_blob>.xml:
    python3 scripts/recorded/build_corpus.py fetch \
        --inputs scripts/recorded/inputs.tsv \
        --mirror-root /work/.mirror --blob-dir /tmp/ngsim/blobs

    # 2. analyse every input, de-duplicate, group, split, copy the kept files
    #    byte for byte and write manifest.csv, SHA256SUMS and SOURCES.md:
    python3 scripts/recorded/build_corpus.py build \
        --inputs scripts/recorded/inputs.tsv --repos scripts/recorded/repos.tsv \
        --blob-dir /tmp/ngsim/blobs --out validation/recorded --write

    # 3. check a built corpus (sha256 of every file, blob id of every copy,
    #    manifest columns, parts and groups):
    python3 scripts/recorded/build_corpus.py check --out validation/recorded

`build` without `--write` only prints the summary.  Run from the repository
root (paths in inputs.tsv `local_file` are relative to it).

Inputs
------
inputs.tsv (tab separated, header row): source_repo, source_commit,
source_path, git_blob, bytes, local_file.  One row per upstream file (the same
blob may appear under several repositories/paths; every occurrence is listed so
that SOURCES.md can say where each duplicate was found).  `local_file` is
optional: if empty the content is read from <blob-dir>/<git_blob>.xml.  Every
file's `git hash-object` is recomputed and must equal `git_blob`.

repos.tsv (tab separated, header row): repo, url, commit, date, licence,
licence_file, priority.  `licence` is an SPDX-like name (BSD-3-Clause, MIT,
Apache-2.0, public domain, GPL-3.0, AGPL-3.0, ..., or "none stated"); it is
written to manifest.csv, so a comma in it is replaced by ";".  `priority`
(smaller = preferred) breaks ties when the same window is available from
several repositories under the same licence class and in the same format.

What `build` does
-----------------
1. Parses each distinct blob (2018b `<obstacle><role>dynamic</role>` and 2020a
   `<dynamicObstacle>` layouts), reading every dynamic obstacle's shape and
   states (time step, x, y, orientation, velocity).
2. Eligibility.  Kept out: names not USA_US101-/USA_Lanker-/USA_Peach-;
   `source` without "NGSIM"; `source` saying "optimized towards criticality";
   set-based (SPOT) files and files whose obstacles have fewer than
   MIN_STEPS time steps (e.g. the 2-step interactive `I-1-1` files); and files
   tagged `critical` whose trajectories are not (>= CONTAIN of their states)
   found in some untagged recorded file (criticality-optimised variants whose
   tracks were altered).
3. Matching.  Within a location, every pair of files is compared state by
   state, allowing a time offset and a translation of the coordinate frame
   (configurations of one CommonRoad map are stored in translated frames): a
   candidate (time offset, translation) is voted from states of the same
   obstacle id with equal velocity and orientation, and then every state is
   looked up (position within POS_TOL m after translation, orientation within
   0.01 rad, same box).  Matches count only for the same id and only if at
   least two vehicles match (a lone vehicle at constant speed matches many
   translated copies of itself).  The result is the number of matched states.
4. Duplicates.  Files whose states are >= CONTAIN contained in another file
   form a duplicate cluster (connected components).  Per cluster, among the
   "full-size" members (>= CONTAIN of the largest state count) the
   representative is a copy from a permissively licensed repository
   (PERMISSIVE: BSD-3-Clause, BSD-2-Clause, MIT, Apache-2.0, public domain,
   CC0-1.0, Unlicense) over one from a GPL/AGPL/LGPL repository over one with
   no stated licence, even if its format is older; then the newest
   commonRoadVersion, then most states, then the repository priority, then
   the path; members it covers >= CONTAIN are dropped, the rest are clustered
   again.  The same order (licence class, then priority) picks which
   occurrence of one blob is named as its source.
5. Groups.  Kept files that share >= MIN_SHARED matched states (>= 1 vehicle-s
   at 10 Hz) are put in one group (union-find): overlapping windows cut from
   the same NGSIM recording at overlapping times.
6. Split.  Groups are named <location>-NN in the order of the smallest
   (map, configuration) number of their member names.  Locations are taken by
   total vehicle-hours (largest first), the groups of a location by
   vehicle-hours (largest first, ties by name), and each group goes to the
   part (`validation` / `reported`) with fewer vehicle-hours so far over all
   locations (tie: `validation`).  If a location with >= 2 groups then sits in
   one part only, its smallest group moves to the other part.  A group never
   straddles the parts.
6b. Size budget (--budget-mb, default 60): before the split, while the kept
   files exceed the budget, the file of a multi-file group with the largest
   share of its states inside another file of its group is left out (ties:
   the larger file).
7. Artefacts in the kept files: boxes of two obstacles overlapping at the first
   time step of one of them, box overlaps at any other time, obstacles that
   never move (max displacement < STILL_M m), jumps > JUMP_M m between
   consecutive states, gaps in time steps, and tracks found under a different
   id in an overlapping file (>= MIN_SHARED states; swapped ids).

Outputs (under --out): <out>/validation/ and <out>/reported/ (the kept files,
one folder per part), manifest.csv (columns FIELDS; the first five are
file,part,dataset,road_type,group, and no value holds a comma: the project
reads it with a plain split(',')), SHA256SUMS and SOURCES.md.

Definitions: dt = timeStepSize; duration_s = (last - first + 1) * dt over all
obstacle states of the file; vehicle_hours = sum over dynamic obstacles of
(last - first + 1) * dt / 3600.
"""

import argparse
import collections
import csv
import hashlib
import io
import math
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

MIN_STEPS = 10        # files whose longest track has fewer states are dropped
POS_TOL = 0.05        # m, position tolerance of a state match
CONTAIN = 0.9         # share of a file's states found in another => duplicate
MIN_SHARED = 10       # matched states that put two kept files in one group
STILL_M = 0.1         # m, "never moves"
JUMP_M = 5.0          # m between consecutive states

LOCATIONS = {
    'US101': ('ngsim-us101', 'freeway'),
    'Lanker': ('ngsim-lankershim', 'arterial'),
    'Peach': ('ngsim-peachtree', 'arterial'),
}
PARTS = ('validation', 'reported')   # the first one wins a tie of the split
# licence classes, best first: permissive, copyleft, anything else ("none stated")
PERMISSIVE = {'bsd-3-clause', 'bsd-2-clause', 'mit', 'apache-2.0', 'public domain',
              'cc0-1.0', 'unlicense'}
COPYLEFT_RE = re.compile(r'^(A|L)?GPL-', re.I)
NAME_RE = re.compile(r'^USA_(US101|Lanker|Peach)-(\d+)_(\d+)_([A-Z])-(\d+)')


# ----------------------------------------------------------------- reading --

def git_blob_id(data):
    return hashlib.sha1(b'blob %d\0' % len(data) + data).hexdigest()


def read_tsv(path):
    with open(path, newline='') as f:
        return list(csv.DictReader(f, delimiter='\t'))


def _num(elem, tag):
    x = elem.find(tag)
    if x is None:
        return None
    ex = x.find('exact')
    if ex is not None and ex.text:
        return float(ex.text)
    if x.text and x.text.strip():
        return float(x.text)
    return None


class Scenario:
    """One parsed CommonRoad file: header and dynamic obstacles."""

    def __init__(self, data):
        root = ET.fromstring(data)
        self.attrib = dict(root.attrib)
        self.version = self.attrib.get('commonRoadVersion', '')
        self.bench = self.attrib.get('benchmarkID', '')
        self.source = self.attrib.get('source', '')
        tags = self.attrib.get('tags', '')
        st = root.find('scenarioTags')
        if st is not None:
            tags += ' ' + ' '.join(c.tag for c in st)
        self.tags = set(t.lower() for t in tags.split())
        self.dt = float(self.attrib.get('timeStepSize', 'nan'))
        self.obstacles = {}     # id -> dict(L, W, type, states=[(t,x,y,th,v)])
        self.untracked = 0      # dynamic obstacles without a trajectory
        for o in root:
            if o.tag == 'obstacle':
                if (o.findtext('role') or '').strip() != 'dynamic':
                    continue
            elif o.tag != 'dynamicObstacle':
                continue
            oid = int(o.get('id'))
            rect = o.find('shape/rectangle')
            L = float(rect.findtext('length')) if rect is not None else 0.0
            W = float(rect.findtext('width')) if rect is not None else 0.0
            states = []
            for s in [o.find('initialState')] + o.findall('trajectory/state'):
                if s is None:
                    continue
                p = s.find('position/point')
                t = _num(s, 'time')
                if p is None or t is None:
                    continue
                states.append((int(round(t)), float(p.findtext('x')),
                               float(p.findtext('y')),
                               _num(s, 'orientation') or 0.0,
                               _num(s, 'velocity') or 0.0))
            if o.find('trajectory') is None:
                self.untracked += 1
            states.sort()
            self.obstacles[oid] = dict(L=L, W=W, type=(o.findtext('type') or '').strip(),
                                       states=states)
        self.n_states = sum(len(o['states']) for o in self.obstacles.values())
        ts = [s[0] for o in self.obstacles.values() for s in o['states']]
        self.t0 = min(ts) if ts else 0
        self.t1 = max(ts) if ts else -1
        self.max_track = max((len(o['states']) for o in self.obstacles.values()), default=0)

    def vehicle_hours(self):
        return sum((o['states'][-1][0] - o['states'][0][0] + 1) * self.dt / 3600.0
                   for o in self.obstacles.values() if o['states'])

    def duration_s(self):
        return (self.t1 - self.t0 + 1) * self.dt

    def fingerprint(self):
        h = hashlib.sha256()
        for oid in sorted(self.obstacles):
            for (t, x, y, _, _) in self.obstacles[oid]['states']:
                h.update(b'%d %d %.2f %.2f\n' % (oid, t, round(x, 2), round(y, 2)))
        return h.hexdigest()


# ---------------------------------------------------------------- matching --

def _flat(sc):
    out = []
    for oid, o in sc.obstacles.items():
        for (t, x, y, th, v) in o['states']:
            out.append((oid, t, x, y, th, v, o['L'], o['W']))
    return out


class Matcher:
    """Id-free, translation-invariant state matching between two scenarios."""

    def __init__(self, scen):
        self.scen = scen
        self.flat = {k: _flat(s) for k, s in scen.items()}
        self.key_index = {}
        self.grid = {}
        for k, fl in self.flat.items():
            ki = collections.defaultdict(list)
            grid = collections.defaultdict(list)
            for st in fl:
                oid, t, x, y, th, v, L, W = st
                ki[(oid, round(v, 2), round(th, 2))].append(st)
                grid[(t, math.floor(x), math.floor(y))].append(st)
            self.key_index[k] = ki
            self.grid[k] = grid
        self.cache = {}

    def match(self, a, b):
        """Return (matched states of a in b, offset, translation, id pairs).

        A candidate (time offset, translation) is voted by states of the same
        obstacle id with equal velocity and orientation (moving states first;
        all states if no moving state votes).  Under the best candidates every
        state of `a` is looked up in `b`; only matches with the same id count,
        and only if at least two vehicles match (one vehicle at constant speed
        matches many translated copies of itself).  Matches with a different
        id under a well-supported candidate are returned in `pairs` too
        (same track, another id)."""
        ck = (a, b)
        if ck in self.cache:
            return self.cache[ck]
        fa, kb = self.flat[a], self.key_index[b]
        ids_b = set(self.scen[b].obstacles)
        best = (0, None, None, {})
        for moving_only in (True, False):
            votes = collections.Counter()
            cand = [s for s in fa if s[0] in ids_b and (abs(s[5]) > 0.5 or not moving_only)]
            step = max(1, len(cand) // 600)
            for st in cand[::step]:
                oid, t, x, y, th, v, L, W = st
                for sb in kb.get((oid, round(v, 2), round(th, 2)), ()):
                    votes[(t - sb[1], round(x - sb[2], 1), round(y - sb[3], 1))] += 1
            if votes:
                break
        for (d, tx, ty), _ in votes.most_common(3):
            pairs = self._verify(a, b, d, tx, ty)
            same = {ia: n for (ia, ib), n in pairs.items() if ia == ib}
            n = sum(same.values()) if len(same) >= 2 else 0
            if n > best[0]:
                best = (n, d, (tx, ty), pairs)
        self.cache[ck] = best
        return best

    def _verify(self, a, b, d, tx, ty):
        grid = self.grid[b]
        pairs = collections.Counter()
        for (oid, t, x, y, th, v, L, W) in self.flat[a]:
            xb, yb, tb = x - tx, y - ty, t - d
            hit = None
            for gx in (math.floor(xb - POS_TOL), math.floor(xb + POS_TOL)):
                for gy in (math.floor(yb - POS_TOL), math.floor(yb + POS_TOL)):
                    for sb in grid.get((tb, gx, gy), ()):
                        if (abs(sb[2] - xb) <= POS_TOL and abs(sb[3] - yb) <= POS_TOL
                                and abs(sb[4] - th) <= 0.01 and abs(sb[6] - L) <= 0.01
                                and abs(sb[7] - W) <= 0.01):
                            hit = sb
                            break
                    if hit:
                        break
                if hit:
                    break
            if hit:
                pairs[(oid, hit[0])] += 1
        return pairs


# --------------------------------------------------------------- artefacts --

def _corners(x, y, th, L, W):
    c, s = math.cos(th), math.sin(th)
    out = []
    for (dx, dy) in ((L / 2, W / 2), (L / 2, -W / 2), (-L / 2, -W / 2), (-L / 2, W / 2)):
        out.append((x + c * dx - s * dy, y + s * dx + c * dy))
    return out


def _boxes_overlap(p, q, margin=0.0):
    """Separating-axis test of two convex quadrilaterals: the smallest overlap
    along the four axes (the penetration depth, m) if it exceeds `margin`,
    else 0."""
    depth = float('inf')
    for poly in (p, q):
        for i in range(4):
            x1, y1 = poly[i]
            x2, y2 = poly[(i + 1) % 4]
            ax, ay = y2 - y1, x1 - x2
            n = math.hypot(ax, ay) or 1.0
            ax, ay = ax / n, ay / n
            pa = [ax * x + ay * y for (x, y) in p]
            qa = [ax * x + ay * y for (x, y) in q]
            ov = min(max(pa), max(qa)) - max(min(pa), min(qa))
            if ov <= margin:
                return 0.0
            depth = min(depth, ov)
    return depth


def artefacts(name, sc):
    rows = []
    still = []
    by_t = collections.defaultdict(list)
    for oid, o in sorted(sc.obstacles.items()):
        st = o['states']
        if not st:
            continue
        first = st[0][0]
        for (t, x, y, th, v) in st:
            by_t[t].append((oid, x, y, th, o['L'], o['W'], t == first))
        # never moves
        disp = max(math.hypot(x - st[0][1], y - st[0][2]) for (_, x, y, _, _) in st)
        if disp < STILL_M:
            still.append((oid, st[0][0], st[-1][0]))
        # jumps and gaps
        for (s0, s1) in zip(st, st[1:]):
            if s1[0] != s0[0] + 1:
                rows.append((name, str(oid), '%d-%d' % (s0[0], s1[0]),
                             'gap in time steps (%d missing)' % (s1[0] - s0[0] - 1)))
            dist = math.hypot(s1[1] - s0[1], s1[2] - s0[2])
            if dist > JUMP_M:
                rows.append((name, str(oid), '%d-%d' % (s0[0], s1[0]),
                             'jump of %.1f m between consecutive states' % dist))
    if still:
        full = [o for (o, a, b) in still if (a, b) == (sc.t0, sc.t1)]
        part_ = ['%d (%d-%d)' % (o, a, b) for (o, a, b) in still if (a, b) != (sc.t0, sc.t1)]
        ids = ', '.join([str(o) for o in full] + part_)
        rows.append((name, ids, '%d-%d' % (sc.t0, sc.t1),
                     'never moves: %d of %d obstacles stay within %.1f m of their first position'
                     ' over their whole track (time steps in brackets where the track is '
                     'shorter than the file)' % (len(still), len(sc.obstacles), STILL_M)))
    # box overlaps
    pairs = {}
    for t in sorted(by_t):
        objs = by_t[t]
        boxes = [(_corners(x, y, th, L, W), math.hypot(L, W) / 2, x, y, oid, fst)
                 for (oid, x, y, th, L, W, fst) in objs]
        for i in range(len(boxes)):
            pi, ri, xi, yi, oi, fi = boxes[i]
            for j in range(i + 1, len(boxes)):
                pj, rj, xj, yj, oj, fj = boxes[j]
                if math.hypot(xi - xj, yi - yj) > ri + rj:
                    continue
                dep = _boxes_overlap(pi, pj, margin=0.05)
                if dep:
                    key = (min(oi, oj), max(oi, oj))
                    e = pairs.setdefault(key, dict(ts=[], first=False, depth=0.0))
                    e['ts'].append(t)
                    e['depth'] = max(e['depth'], dep)
                    e['first'] = e['first'] or fi or fj
    for (oi, oj), e in sorted(pairs.items()):
        ts = e['ts']
        what = ('boxes overlap at the first time step of one of them'
                if e['first'] else 'boxes overlap')
        rows.append((name, '%d, %d' % (oi, oj), _ranges(ts),
                     '%s (%d steps, up to %.2f m deep)' % (what, len(ts), e['depth'])))
    return rows


def _ranges(ts):
    ts = sorted(set(ts))
    out, start, prev = [], ts[0], ts[0]
    for t in ts[1:]:
        if t != prev + 1:
            out.append((start, prev))
            start = t
        prev = t
    out.append((start, prev))
    return ', '.join('%d' % a if a == b else '%d-%d' % (a, b) for a, b in out)


# ------------------------------------------------------------------- build --

def version_rank(v):
    m = re.match(r'(\d{4})([a-z]?)', v or '')
    return (int(m.group(1)), m.group(2)) if m else (0, '')


def name_key(name):
    m = NAME_RE.match(name)
    return (int(m.group(2)), int(m.group(3)), m.group(4), int(m.group(5))) if m else (9999,)


def load(args):
    rows = read_tsv(args.inputs)
    repos = {r['repo']: r for r in read_tsv(args.repos)}
    blobs = {}
    for r in rows:
        b = r['git_blob']
        if b in blobs:
            blobs[b]['occ'].append(r)
            continue
        path = r.get('local_file') or os.path.join(args.blob_dir, b + '.xml')
        with open(path, 'rb') as f:
            data = f.read()
        if git_blob_id(data) != b:
            sys.exit('blob id mismatch for %s (%s)' % (path, r['source_path']))
        if int(r['bytes']) != len(data):
            sys.exit('size mismatch for %s' % path)
        blobs[b] = dict(blob=b, data=data, occ=[r], path=path)
    return blobs, repos


def licence_rank(licence):
    """0 permissive, 1 GPL/AGPL/LGPL, 2 anything else (e.g. "none stated")."""
    lic = (licence or '').strip()
    if lic.lower() in PERMISSIVE:
        return 0
    if COPYLEFT_RE.match(lic):
        return 1
    return 2


def csv_licence(licence):
    # manifest.csv is read by a plain split(','): no comma in the licence
    return ' '.join(licence.replace(',', ';').split())


def choose_occurrence(occ, repos):
    return sorted(occ, key=lambda r: (licence_rank(repos[r['source_repo']]['licence']),
                                      int(repos[r['source_repo']]['priority']),
                                      r['source_repo'], r['source_path']))[0]


def build(args):
    blobs, repos = load(args)
    excluded = []       # (blob, reason)
    scen = {}
    for b, e in sorted(blobs.items()):
        occ = choose_occurrence(e['occ'], repos)
        e['name'] = os.path.basename(occ['source_path'])
        try:
            sc = Scenario(e['data'])
        except ET.ParseError as ex:
            excluded.append((b, 'XML parse error: %s' % ex))
            continue
        e['sc'] = sc
        m = NAME_RE.match(e['name'])
        if not m:
            excluded.append((b, 'not a USA_US101/Lanker/Peach name'))
        elif 'NGSIM' not in sc.source:
            excluded.append((b, 'source attribute does not name NGSIM'))
        elif 'optimized towards criticality' in sc.source:
            excluded.append((b, 'source says "optimized towards criticality" (modified tracks)'))
        elif 'SPOT' in sc.source or 2 * sc.untracked > len(sc.obstacles):
            excluded.append((b, 'set-based prediction (SPOT): obstacles have occupancy sets, '
                                'not trajectories'))
        elif sc.max_track < MIN_STEPS:
            excluded.append((b, 'obstacles have at most %d states (interactive/short file)'
                             % sc.max_track))
        else:
            e['loc'] = m.group(1)
            scen[b] = sc
    # identical fingerprints collapse before pairwise matching
    matcher = Matcher(scen)
    by_loc = collections.defaultdict(list)
    for b in scen:
        by_loc[blobs[b]['loc']].append(b)
    cover = {}          # (a, b) -> share of a's states found in b
    shared = {}         # (a, b) -> matched states of a in b
    for loc, bl in by_loc.items():
        for a in bl:
            for b in bl:
                if a == b:
                    continue
                n, d, tr, pairs = matcher.match(a, b)
                shared[(a, b)] = n
                cover[(a, b)] = n / max(1, scen[a].n_states)
    # critical-tagged files must be corroborated by an untagged file
    untagged = [b for b in scen if 'critical' not in scen[b].tags]
    for b in sorted(scen):
        if 'critical' in scen[b].tags:
            best = max([cover.get((b, u), 0.0) for u in untagged
                        if blobs[u]['loc'] == blobs[b]['loc']] or [0.0])
            if best < CONTAIN:
                excluded.append((b, 'tagged critical and only %.0f%% of its states occur in '
                                    'an untagged recorded file (altered tracks)' % (100 * best)))
                del scen[b]
    elig = sorted(scen, key=lambda b: (blobs[b]['loc'], name_key(blobs[b]['name']), b))
    # duplicate clusters
    parent = {b: b for b in elig}

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a in elig:
        for b in elig:
            if a < b and (cover.get((a, b), 0) >= CONTAIN or cover.get((b, a), 0) >= CONTAIN):
                parent[find(a)] = find(b)
    clusters = collections.defaultdict(list)
    for b in elig:
        clusters[find(b)].append(b)
    kept, dropped = [], []      # dropped: (blob, rep blob, coverage)

    def pref(b):
        occ = choose_occurrence(blobs[b]['occ'], repos)
        year, letter = version_rank(scen[b].version)
        return (licence_rank(repos[occ['source_repo']]['licence']),
                -year, _neg(letter), -scen[b].n_states,
                int(repos[occ['source_repo']]['priority']), occ['source_repo'],
                occ['source_path'])

    for root_, members in clusters.items():
        rest = list(members)
        while rest:
            big = max(scen[b].n_states for b in rest)
            full = [b for b in rest if scen[b].n_states >= CONTAIN * big]
            rep = sorted(full, key=pref)[0]
            kept.append(rep)
            nxt = []
            for b in rest:
                if b == rep:
                    continue
                if cover.get((b, rep), 0) >= CONTAIN:
                    dropped.append((b, rep, cover[(b, rep)]))
                else:
                    nxt.append(b)
            rest = nxt
    # groups among kept files
    gpar = {b: b for b in kept}

    def gfind(x):
        while gpar[x] != x:
            gpar[x] = gpar[gpar[x]]
            x = gpar[x]
        return x

    overlaps = []
    for a in kept:
        for b in kept:
            if a < b and blobs[a]['loc'] == blobs[b]['loc']:
                n = max(shared.get((a, b), 0), shared.get((b, a), 0))
                if n >= MIN_SHARED:
                    gpar[gfind(a)] = gfind(b)
                    overlaps.append((a, b, shared.get((a, b), 0), shared.get((b, a), 0)))
    groups = collections.defaultdict(list)
    for b in kept:
        groups[gfind(b)].append(b)
    # size budget: drop the most redundant files of multi-file groups first
    trimmed = []        # (blob, most overlapping other file, share of states in it)
    total = sum(len(blobs[b]['data']) for b in kept)
    budget = args.budget_mb * 1e6
    while total > budget:
        best = None
        for members in groups.values():
            for b in members:
                others = [m for m in members if m != b]
                if not others:
                    continue
                c, m = max((cover.get((b, m), 0.0), m) for m in others)
                key = (c, len(blobs[b]['data']), blobs[b]['name'])
                if best is None or key > best[0]:
                    best = (key, b, m, c)
        if best is None:
            break
        _, b, m, c = best
        trimmed.append((b, m, c))
        total -= len(blobs[b]['data'])
        for members in groups.values():
            if b in members:
                members.remove(b)
        kept.remove(b)
    # groups again, among the files that stay (a left-out file no longer links
    # the windows it overlapped)
    overlaps = [o for o in overlaps if o[0] in kept and o[1] in kept]
    gpar = {b: b for b in kept}
    for (a, b, _, _) in overlaps:
        gpar[gfind(a)] = gfind(b)
    groups = collections.defaultdict(list)
    for b in kept:
        groups[gfind(b)].append(b)
    glist = []
    for members in groups.values():
        members.sort(key=lambda b: name_key(blobs[b]['name']))
        glist.append(members)
    glist.sort(key=lambda m: (blobs[m[0]]['loc'], name_key(blobs[m[0]]['name'])))
    gname, part = {}, {}
    counters = collections.Counter()
    gvh = {}
    for members in glist:
        loc = blobs[members[0]]['loc']
        counters[loc] += 1
        g = '%s-%02d' % (LOCATIONS[loc][0].split('-')[1], counters[loc])
        gvh[g] = sum(scen[b].vehicle_hours() for b in members)
        for b in members:
            gname[b] = g
    # split: locations by total vehicle-hours (largest first), groups of a
    # location by vehicle-hours (largest first, ties by name); each group goes
    # to the part with fewer vehicle-hours so far (tie: the first of PARTS)
    gmembers = collections.defaultdict(list)
    for b in kept:
        gmembers[gname[b]].append(b)
    gloc = {g: blobs[m[0]]['loc'] for g, m in gmembers.items()}
    locvh = collections.Counter()
    for g, v in gvh.items():
        locvh[gloc[g]] += v
    pa, pb = PARTS
    tot = {pa: 0.0, pb: 0.0}
    gpart = {}
    for loc in sorted(locvh, key=lambda l: (-locvh[l], l)):
        gs = sorted((g for g in gvh if gloc[g] == loc), key=lambda g: (-gvh[g], g))
        for g in gs:
            p = pa if tot[pa] <= tot[pb] else pb
            gpart[g] = p
            tot[p] += gvh[g]
        # a location with >= 2 groups must be in both parts
        if len(gs) >= 2 and len(set(gpart[g] for g in gs)) == 1:
            g = sorted(gs, key=lambda g: (gvh[g], g))[0]
            old = gpart[g]
            new_ = pb if old == pa else pa
            gpart[g] = new_
            tot[old] -= gvh[g]
            tot[new_] += gvh[g]
    vh_loc = collections.defaultdict(lambda: {pa: 0.0, pb: 0.0})
    for g, p in gpart.items():
        vh_loc[gloc[g]][p] += gvh[g]
        for b in gmembers[g]:
            part[b] = p
    # swapped ids: id-free matching paired different ids
    swaps = []
    for a in kept:
        for b in kept:
            if a != b and blobs[a]['loc'] == blobs[b]['loc'] and shared.get((a, b), 0) >= MIN_SHARED:
                pairs = matcher.match(a, b)[3]
                for (ia, ib), n in sorted(pairs.items()):
                    if ia != ib and n >= MIN_SHARED:
                        swaps.append((blobs[a]['name'], blobs[b]['name'], ia, ib, n))
    return dict(blobs=blobs, repos=repos, scen=scen, excluded=excluded, kept=kept, trimmed=trimmed,
                budget_mb=args.budget_mb,
                dropped=dropped, gname=gname, part=part, overlaps=overlaps,
                vh_loc=vh_loc, swaps=swaps, cover=cover, shared=shared, matcher=matcher)


def _neg(s):
    # newer letter first: 'b' > 'a' within a year
    return -ord(s) if s else 0


def manifest_rows(res):
    blobs, scen, repos = res['blobs'], res['scen'], res['repos']
    rows = []
    for b in res['kept']:
        e, sc = blobs[b], scen[b]
        occ = choose_occurrence(e['occ'], repos)
        ds, rt = LOCATIONS[e['loc']]
        rows.append(dict(file=e['name'], part=res['part'][b], dataset=ds, road_type=rt,
                         group=res['gname'][b], duration_s='%.1f' % sc.duration_s(),
                         n_vehicles=len(sc.obstacles), vehicle_hours='%.6f' % sc.vehicle_hours(),
                         dt_s='%g' % sc.dt, source_repo=occ['source_repo'],
                         source_commit=occ['source_commit'], source_path=occ['source_path'],
                         git_blob=b, bytes=len(e['data']),
                         licence=csv_licence(repos[occ['source_repo']]['licence'])))
    rows.sort(key=lambda r: (PARTS.index(r['part']), r['dataset'], name_key(r['file'])))
    return rows


FIELDS = ['file', 'part', 'dataset', 'road_type', 'group', 'duration_s', 'n_vehicles',
          'vehicle_hours', 'dt_s', 'source_repo', 'source_commit', 'source_path', 'git_blob',
          'bytes', 'licence']


def write(res, rows, args):
    out = args.out
    for p in PARTS:
        d = os.path.join(out, p)
        if os.path.isdir(d):
            for f in os.listdir(d):
                if f.endswith('.xml'):
                    os.remove(os.path.join(d, f))
        os.makedirs(d, exist_ok=True)
    names = set()
    for r in rows:
        if r['file'] in names:
            sys.exit('file name collision: %s' % r['file'])
        names.add(r['file'])
        with open(os.path.join(out, r['part'], r['file']), 'wb') as f:
            f.write(res['blobs'][r['git_blob']]['data'])
    for r in rows:
        for k in FIELDS:
            if any(c in str(r[k]) for c in ',"\n'):
                sys.exit('manifest.csv: %s of %s holds a comma, quote or newline: %r'
                         % (k, r['file'], r[k]))
    with open(os.path.join(out, 'manifest.csv'), 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=FIELDS, lineterminator='\n')
        w.writeheader()
        w.writerows(rows)
    sums = []
    for r in rows:
        rel = '%s/%s' % (r['part'], r['file'])
        sums.append((rel, hashlib.sha256(res['blobs'][r['git_blob']]['data']).hexdigest()))
    with open(os.path.join(out, 'manifest.csv'), 'rb') as f:
        sums.append(('manifest.csv', hashlib.sha256(f.read()).hexdigest()))
    sums.sort()
    with open(os.path.join(out, 'SHA256SUMS'), 'w') as f:
        for rel, h in sums:
            f.write('%s  %s\n' % (h, rel))
    with open(os.path.join(out, 'SOURCES.md'), 'w') as f:
        f.write(sources_md(res, rows))


def sources_md(res, rows):
    blobs, scen, repos = res['blobs'], res['scen'], res['repos']
    o = io.StringIO()
    total = sum(int(r['bytes']) for r in rows)
    o.write('# Recorded NGSIM traffic as CommonRoad scenarios: where every file comes from\n\n')
    o.write('Generated by `scripts/recorded/build_corpus.py build --write` from '
            '`scripts/recorded/inputs.tsv` and `scripts/recorded/repos.tsv` (its docstring has '
            'the commands); do not edit by hand, change the script or its inputs and run it '
            'again.\n\n')
    o.write('%d files, %d distinct recording windows in %d groups, %.1f MB (%d bytes). Every file '
            'is copied byte for byte from the upstream git blob named in `manifest.csv` '
            '(`git hash-object` of the copy equals `git_blob`); `SHA256SUMS` lists the sha256 of '
            'every copy and of `manifest.csv`.\n\n'
            % (len(rows), len(rows), len(set(r['group'] for r in rows)), total / 1e6, total))
    o.write('## The data\n\n'
            'The trajectories are the Next Generation Simulation (NGSIM) vehicle trajectories of '
            'the US Department of Transportation, Federal Highway Administration (FHWA): '
            'US-101 (Hollywood Freeway, Los Angeles; a freeway), Lankershim Boulevard (Los '
            'Angeles; an arterial with four signalised intersections) and Peachtree Street '
            '(Atlanta; an arterial with five intersections). NGSIM is US federal government '
            'work, published as public data (data.transportation.gov, "NGSIM Vehicle '
            'Trajectories and Supporting Data"). The CommonRoad scenario files were made from '
            'it by the Cyber-Physical Systems group of the Technical University of Munich '
            '(`source="Next Generation Simulation (NGSIM) and OpenStreetMaps (OSM)"`, '
            'authors in each file\'s `<commonRoad author=...>`); the lanelet maps come from '
            'OpenStreetMap. The `licence` column of `manifest.csv` is the licence of the '
            'repository each copy was taken from (its LICENSE file); none of these repositories '
            'states a separate licence for its scenario files.\n\n')
    o.write('## Source repositories\n\n')
    o.write('| repository | commit | date | licence (file) | files kept from it |\n|---|---|---|---|---|\n')
    used = collections.Counter(r['source_repo'] for r in rows)
    for rp in sorted(repos.values(), key=lambda r: (int(r['priority']), r['repo'])):
        o.write('| [%s](%s) | `%s` | %s | %s (`%s`) | %d |\n'
                % (rp['repo'], rp['url'], rp['commit'], rp['date'], rp['licence'],
                   rp['licence_file'], used.get(rp['repo'], 0)))
    o.write('\nRepositories that were searched but hold no NGSIM scene, or only Git LFS pointers '
            '(no content), are named in the notes at the end.\n\n')
    o.write('## Files kept\n\n')
    o.write('| file | part | group | version | vehicles | steps | vehicle-h | from | upstream path |'
            '\n|---|---|---|---|---|---|---|---|---|\n')
    for r in sorted(rows, key=lambda r: (r['dataset'], name_key(r['file']))):
        sc = scen[r['git_blob']]
        o.write('| %s | %s | %s | %s | %s | %d | %.4f | %s | `%s` |\n'
                % (r['file'], r['part'], r['group'], sc.version, r['n_vehicles'],
                   sc.t1 - sc.t0 + 1, sc.vehicle_hours(), r['source_repo'], r['source_path']))
    o.write('\nOther copies of the same blob (same `git_blob`) were found at:\n\n')
    for r in sorted(rows, key=lambda r: (r['dataset'], name_key(r['file']))):
        occ = [x for x in blobs[r['git_blob']]['occ']
               if (x['source_repo'], x['source_path']) != (r['source_repo'], r['source_path'])]
        if occ:
            o.write('- %s: %s\n' % (r['file'], '; '.join('%s `%s`' % (x['source_repo'], x['source_path'])
                                                         for x in occ)))
    o.write('\n## How duplicates were found\n\n'
            'Identical blobs are one file. Different blobs of one location are compared state '
            'by state, allowing a time offset and a translation of the frame (the '
            'configurations `_<m>` of one CommonRoad map `<n>` are stored in translated frames, '
            'and 2018b and 2020a files of one window differ in layout, not in numbers): a '
            'candidate (time offset, translation) is voted from states of the same obstacle id '
            'with equal velocity and orientation, and then every state is looked up (position '
            'within %.2f m after translation, orientation within 0.01 rad, same box); matches '
            'count for the same id only, and only if at least two vehicles match. A file whose '
            'states are at least %d%% found in another file is a duplicate of it; of a set of '
            'duplicates the kept one is a copy from a permissively licensed repository '
            '(BSD-3-Clause, MIT, Apache-2.0, public domain) over one from a GPL/AGPL repository, '
            'even if its format is older; then the newest `commonRoadVersion` (2020a over '
            '2018b), then the one with most states, then the repository order of the table '
            'above. Kept '
            'files sharing at least %d matched states are overlapping windows of one recording '
            'and form one group.\n\n' % (POS_TOL, int(CONTAIN * 100), MIN_SHARED))
    o.write('### Duplicates dropped\n\n| dropped file (version) | blob | found at | duplicate of '
            '(kept) | share of its states in the kept file |\n|---|---|---|---|---|\n')
    for (b, rep, c) in sorted(res['dropped'], key=lambda x: (blobs[x[1]]['loc'],
                                                            name_key(blobs[x[1]]['name']),
                                                            name_key(blobs[x[0]]['name']))):
        sc = scen[b]
        o.write('| %s (%s) | `%s` | %s | %s | %.1f%% |\n'
                % (blobs[b]['name'], sc.version, b[:10],
                   '; '.join('%s `%s`' % (x['source_repo'], x['source_path']) for x in blobs[b]['occ']),
                   blobs[rep]['name'] + ('' if rep in res['kept'] else
                                         ' (itself left out for size, below)'), 100 * c))
    o.write('\n### Left out to keep the corpus under %.0f MB\n\n' % res['budget_mb'])
    if res['trimmed']:
        o.write('Distinct windows, but the most redundant ones: while the corpus was over the '
                'budget, the file with the largest share of its states inside another kept file '
                'of its group was dropped (ties: the larger file). Their groups are unchanged.\n\n'
                '| file (version) | blob | found at | bytes | share of its states in | |\n'
                '|---|---|---|---|---|---|\n')
        for (b, m, c) in res['trimmed']:
            o.write('| %s (%s) | `%s` | %s | %d | %s | %.1f%% |\n'
                    % (blobs[b]['name'], scen[b].version, b[:10],
                       '; '.join('%s `%s`' % (x['source_repo'], x['source_path'])
                                 for x in blobs[b]['occ']),
                       len(blobs[b]['data']), blobs[m]['name'], 100 * c))
    else:
        o.write('None.\n')
    o.write('\n### Files left out (not recorded NGSIM tracks, or unusable)\n\n| file (version) | blob | '
            'found at | why |\n|---|---|---|---|\n')
    for (b, why) in sorted(res['excluded'], key=lambda x: (name_key(blobs[x[0]]['name']), x[0])):
        e = blobs[b]
        ver = e['sc'].version if 'sc' in e else '?'
        o.write('| %s (%s) | `%s` | %s | %s |\n'
                % (e['name'], ver, b[:10],
                   '; '.join('%s `%s`' % (x['source_repo'], x['source_path']) for x in e['occ']), why))
    o.write('\n### Overlapping windows (kept, same group)\n\n')
    if res['overlaps']:
        o.write('| file A | file B | states of A in B | states of B in A |\n|---|---|---|---|\n')
        for (a, b, nab, nba) in res['overlaps']:
            o.write('| %s | %s | %d of %d | %d of %d |\n'
                    % (blobs[a]['name'], blobs[b]['name'], nab, scen[a].n_states, nba,
                       scen[b].n_states))
    else:
        o.write('None: no two kept files share %d or more states.\n' % MIN_SHARED)
    o.write('\n## Split\n\n'
            'Groups are named `<location>-NN` in the order of the smallest (map, configuration) '
            'number of their file names. Locations are taken by total vehicle-hours (largest '
            'first), the groups of a location by vehicle-hours (largest first, ties by name), '
            'and each group goes to the part (`validation` or `reported`) that has fewer '
            'vehicle-hours so far over all locations (a tie goes to `validation`). If a location '
            'with two or more '
            'groups then sits in one part only, its smallest group moves to the other part. A '
            'group never straddles the parts.\n\n')
    gv = collections.defaultdict(float)
    for r in rows:
        gv[(r['dataset'], r['group'])] += float(r['vehicle_hours'])
    for ds in sorted(set(k[0] for k in gv)):
        tot_ds = sum(v for k, v in gv.items() if k[0] == ds)
        big = max((v, k[1]) for k, v in gv.items() if k[0] == ds)
        if big[0] > 0.5 * tot_ds:
            o.write('`%s` alone holds %.0f%% of the %s vehicle-hours (windows that overlap each '
                    'other in a chain), so %s cannot be split evenly; the other locations even '
                    'out the totals.\n\n' % (big[1], 100 * big[0] / tot_ds, ds, ds))
    o.write('| dataset | part | windows | groups | vehicles | vehicle-hours | MB |\n|---|---|---|---|---|---|---|\n')
    agg = collections.defaultdict(lambda: [0, set(), 0, 0.0, 0])
    for r in rows:
        for key in ((r['dataset'], r['part']), (r['dataset'], 'both'), ('all', r['part']),
                    ('all', 'both')):
            a = agg[key]
            a[0] += 1
            a[1].add(r['group'])
            a[2] += int(r['n_vehicles'])
            a[3] += float(r['vehicle_hours'])
            a[4] += int(r['bytes'])
    for key in sorted(agg, key=lambda k: (k[0] == 'all', k[0], list(PARTS + ('both',)).index(k[1]))):
        a = agg[key]
        o.write('| %s | %s | %d | %d | %d | %.3f | %.1f |\n'
                % (key[0], key[1], a[0], len(a[1]), a[2], a[3], a[4] / 1e6))
    o.write('\nVehicle-hours of a file: the sum over its dynamic obstacles of (last time step - '
            'first time step + 1) x timeStepSize / 3600. Every file has timeStepSize 0.1 s.\n\n')
    o.write('## Artefacts in the tracks\n\n'
            'Checked in every kept file: boxes (length x width, centred on the position, turned '
            'by the orientation) of two obstacles overlapping by more than 5 cm at the first time '
            'step of one of them or at any other step; obstacles that never move (largest '
            'distance from the first position < %.1f m); jumps of more than %.0f m between '
            'consecutive states; gaps in time steps; and tracks found under a different id in an '
            'overlapping file (swapped ids).\n\n' % (STILL_M, JUMP_M))
    arts = []
    for b in res['kept']:
        arts.extend(artefacts(blobs[b]['name'], scen[b]))
    arts.sort(key=lambda r: (NAME_RE.match(r[0]).group(1), name_key(r[0]), r[0], r[3], r[1]))
    counts = collections.Counter()
    for r in arts:
        counts[r[3].split(' (')[0].split(':')[0].split(' of ')[0]] += 1
    o.write('Summary: %s.\n\n' % (', '.join('%s: %d' % kv for kv in sorted(counts.items())) or 'none'))
    o.write('| file | obstacle ids | time steps | what |\n|---|---|---|---|\n')
    for r in arts:
        o.write('| %s | %s | %s | %s |\n' % r)
    for (fa, fb, ia, ib, n) in res['swaps']:
        o.write('| %s | %d (= %d in %s) | - | same track under another id (%d states) |\n'
                % (fa, ia, ib, fb, n))
    none = [w for w, k in (('jumps', 'jump'), ('gaps in time steps', 'gap'))
            if not any(k in r[3] for r in arts)]
    if not res['swaps']:
        none.append('swapped ids')
    if none:
        o.write('\nNot found in any kept file: %s.\n' % ', '.join(none))
    o.write('\n## Notes\n\n')
    n_gpl = sum(1 for r in rows if r['source_repo'] == 'hans66hsu/commonroad-search')
    o.write(NOTES.replace('{N_GPL_ONLY}', str(n_gpl)))
    return o.getvalue()


NOTES = """\
- Searched (git snapshots at the commits above, every file whose name starts with
  `USA_US101`, `USA_Lanker` or `USA_Peach`): the repositories in the table, and also
  CommonRoad/commonroad-route-planner and CommonRoad/commonroad-velocity-planner, whose
  `scenarios/USA_*.xml` (US101-3_4, -4_3, -22_1, -29_1, -32_1, Lanker-1_2, -2_6, -2_18,
  -2_26, Peach-2_1, -3_1, -4_1) are Git LFS pointers only (131-132 bytes, no content in
  the snapshot); CommonRoad/commonroad-reactive-planner, -rule-simplification,
  -scenario-factory, -control, -openscenario-converter, -carla-interface, SanDRA,
  ltl-augmentation, repair-to-drive, YangSVM/commonroad_planner,
  Dixon-Huang/commonroad-geometric, LEe-QIaNGG/commonroad-interactive-scenarios-master,
  zhangbw97/Commonroad_reachability_search, BaileyS03/CommonRoad-2023WS and
  studybox/commonRoadComplements hold no NGSIM scene. Not available here:
  CommonRoad/traffic-rule-monitoring, -stl-monitor, -reach-semantic, rv-monitors,
  -criticality-enhancement, -dataset-converter (no snapshot), CommonRoad/drplanner and
  zhangbw97/commonroad-trajectory-transformer (snapshots over the 500 MiB limit).
- Of copies of one window, one from a permissively licensed repository (BSD-3-Clause,
  MIT, Apache-2.0, public domain) is kept over one from a GPL/AGPL repository even if its
  format is older (2018b), then the newest format (2020a over 2018b), then a CommonRoad
  repository if possible. So USA_Lanker-1_1_T-1.xml is the 2018b copy of
  CommonRoad/commonroad-io (BSD-3-Clause; the same 24 vehicles and states as the 2020a copy
  of CommonRoad/environment-model, AGPL-3.0, which is dropped as its duplicate).
  {N_GPL_ONLY} of the kept windows exist only as 2018b files of hans66hsu/commonroad-search (a 2019
  copy of TUM's commonroad-search exercises, licensed GPL-3.0 by its LICENSE.txt) and are
  kept from there, with that licence.
- The size budget (above) leaves out the most redundant files whatever their licence.
- Files of one CommonRoad map `USA_<loc>-<n>_*` with different configurations `<m>` are
  often the same window again (same NGSIM vehicle ids and states, in a frame translated by
  tens of metres); windows of different maps `<n>` of US-101 and of Lankershim map 2 also
  share vehicles at shifted times (road sections recorded at the same time). The same
  obstacle id denotes the same vehicle across these files.
- 2020a and 2018b copies of one window can differ by one obstacle (e.g. US101-3_1 and
  US101-4_1 2020a have one obstacle fewer than the 2018b copies; that obstacle has a single
  state in the 2018b file), so such pairs match 99.9%, not 100%.
- Files tagged `critical` whose tracks equal an untagged recorded file are recorded traffic
  with another planning problem and count as duplicates; the short `critical` files
  (27-34 time steps, authors Koschi / Klischat) share almost no states with any recorded
  window and were left out, like the four whose `source` says "optimized towards
  criticality".
- No file failed to parse; every copy's `git hash-object` equals its upstream blob id.
  The corpus copy of USA_US101-5_1_T-1.xml is CriMe's blob, byte-identical to
  `tests/data/external/commonroad/USA_US101-5_1_T-1.xml` (read from there).
"""


def summary(res, rows):
    agg = collections.defaultdict(lambda: [0, 0.0, 0])
    for r in rows:
        for k in ((r['dataset'], r['part']), (r['dataset'], '*'), ('*', r['part']), ('*', '*')):
            agg[k][0] += 1
            agg[k][1] += float(r['vehicle_hours'])
            agg[k][2] += int(r['bytes'])
    for k in sorted(agg):
        print('%-18s %-7s files=%3d vh=%.3f MB=%.1f' % (k[0], k[1], agg[k][0], agg[k][1], agg[k][2] / 1e6))
    print('dropped duplicates:', len(res['dropped']), 'excluded:', len(res['excluded']),
          'overlaps:', len(res['overlaps']))


def cmd_fetch(args):
    os.makedirs(args.blob_dir, exist_ok=True)
    for r in read_tsv(args.inputs):
        if r.get('local_file'):
            continue
        dst = os.path.join(args.blob_dir, r['git_blob'] + '.xml')
        if os.path.exists(dst):
            continue
        gd = os.path.join(args.mirror_root, r['source_repo'].replace('/', '+'), 'repo')
        if os.path.isdir(os.path.join(gd, '.git')):
            gd = os.path.join(gd, '.git')
        data = subprocess.run(['git', '--git-dir', gd, 'cat-file', 'blob', r['git_blob']],
                              check=True, stdout=subprocess.PIPE).stdout
        with open(dst, 'wb') as f:
            f.write(data)


def cmd_check(args):
    bad = 0
    with open(os.path.join(args.out, 'SHA256SUMS')) as f:
        for line in f:
            h, rel = line.rstrip('\n').split('  ', 1)
            with open(os.path.join(args.out, rel), 'rb') as g:
                if hashlib.sha256(g.read()).hexdigest() != h:
                    print('sha256 mismatch:', rel)
                    bad += 1
    with open(os.path.join(args.out, 'manifest.csv'), newline='') as f:
        text = f.read()
    lines = text.splitlines()
    head = lines[0].split(',')
    if head[:5] != FIELDS[:5]:
        print('manifest.csv: first columns are %s, not %s' % (head[:5], FIELDS[:5]))
        bad += 1
    for i, line in enumerate(lines[1:], 2):
        # read as the project's plain reader does: split(',') must give every column
        if len(line.split(',')) != len(head):
            print('manifest.csv row %d: %d fields by split(","), not %d'
                  % (i, len(line.split(',')), len(head)))
            bad += 1
    group_part = {}
    listed = collections.defaultdict(set)
    for r in csv.DictReader(io.StringIO(text)):
        if r['part'] not in PARTS:
            print('unknown part %r: %s' % (r['part'], r['file']))
            bad += 1
            continue
        if ',' in r.get('licence', ''):
            print('comma in licence:', r['file'])
            bad += 1
        if group_part.setdefault(r['group'], r['part']) != r['part']:
            print('group %s in both parts' % r['group'])
            bad += 1
        listed[r['part']].add(r['file'])
        with open(os.path.join(args.out, r['part'], r['file']), 'rb') as g:
            if git_blob_id(g.read()) != r['git_blob']:
                print('blob mismatch:', r['file'])
                bad += 1
    for p in PARTS:
        d = os.path.join(args.out, p)
        for fn in sorted(os.listdir(d)) if os.path.isdir(d) else []:
            if fn not in listed[p]:
                print('not in manifest.csv: %s/%s' % (p, fn))
                bad += 1
    for fn in sorted(os.listdir(args.out)):
        if os.path.isdir(os.path.join(args.out, fn)) and fn not in PARTS:
            print('stray folder (not a part):', fn)
            bad += 1
    print('ok' if not bad else '%d problems' % bad)
    return 1 if bad else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    sub = ap.add_subparsers(dest='cmd', required=True)
    f = sub.add_parser('fetch')
    f.add_argument('--inputs', required=True)
    f.add_argument('--mirror-root', required=True)
    f.add_argument('--blob-dir', required=True)
    b = sub.add_parser('build')
    b.add_argument('--inputs', required=True)
    b.add_argument('--repos', required=True)
    b.add_argument('--blob-dir', default='')
    b.add_argument('--out', default='validation/recorded')
    b.add_argument('--write', action='store_true')
    b.add_argument('--budget-mb', type=float, default=60.0,
                   help='drop redundant overlapping files until the corpus is this small')
    c = sub.add_parser('check')
    c.add_argument('--out', default='validation/recorded')
    args = ap.parse_args()
    if args.cmd == 'fetch':
        return cmd_fetch(args)
    if args.cmd == 'check':
        return cmd_check(args)
    res = build(args)
    rows = manifest_rows(res)
    summary(res, rows)
    if args.write:
        write(res, rows, args)
    return 0


if __name__ == '__main__':
    sys.exit(main())

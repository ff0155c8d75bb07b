// Plain-word explanations of a reading, built from the Observation (core/src/recognizer/
// observation.rs), the pose table (poses_json()) and the decision table (decision_json()).

const FINGER_NAMES = ['thumb', 'index', 'middle', 'ring', 'little'];

/** Names of the fingers in a FingerSet bit mask. */
export function fingerNames(mask) {
  return FINGER_NAMES.filter((_, i) => mask & (1 << i));
}

export function listWords(words) {
  if (words.length <= 1) return words.join('');
  return words.slice(0, -1).join(', ') + ' and ' + words[words.length - 1];
}

/** Segment count and thumb flag a pose shows (docs/poses.md). */
export function expected(info) {
  const n = fingerNames(info.fingers).length;
  return { n, thumb: (info.fingers & 1) !== 0 };
}

// The recogniser's decision table (WasmRecognizer.decision_json(): its thresholds and, for
// each segment count and thumb flag, the pose above and at or below the θmax threshold).
let TABLE = { rows: [] };
export function useDecisionTable(table) { TABLE = table; }

/** The pose's angle rule, if its row has one: {threshold, above}. */
export function angleRule(info) {
  const row = TABLE.rows.find((r) => r.threshold_deg != null && (r.above === info.label || r.at_or_below === info.label));
  return row ? { threshold: row.threshold_deg, above: row.above === info.label } : null;
}

const deg = (v) => `${Math.round(v)}°`;

const presence = (v) => `presence ${v.toFixed(2)}`;

/** The best hand-presence score the learned check gave any skin region, or null. */
export function bestPresence(obs) {
  const ps = (obs.candidates || []).map((c) => c.presence).filter((p) => p != null);
  return ps.length ? Math.max(...ps) : null;
}

/** What the learned check (the hand landmark net) read: fingers, presence and pose. */
function describeLandmarks(obs) {
  const lm = obs.landmarks;
  const names = fingerNames(lm.fingers);
  const head = `landmarks (${presence(lm.presence)}${lm.tracked ? ', tracked' : ''})`;
  if (!names.length) return `${head}: I see a closed fist (no finger out): "no answer yet".`;
  let s = `${head}: I see ${listWords(names)}`;
  const h = obs.hand;
  if (h && names.length >= 2) {
    s += `, widest angle ${deg(h.theta_max_deg)}`;
    if (obs.threshold_deg != null) s += ` (threshold ${deg(obs.threshold_deg)})`;
  }
  s += obs.pose ? ` → ${obs.pose}` : ': no pose has these fingers';
  return s;
}

const percent = (f) => `${Math.round(100 * f)} %`;

/**
 * The empty-scene picture (the recogniser's reference frame) as the observation reports it
 * (mask.background, mask.changed_fraction): { state, text, changed } in plain words.
 */
export function referenceWords(obs) {
  const m = obs && obs.mask;
  const state = (m && m.background) || 'none';
  const changed = state === 'used' || state === 'stale' ? percent(m.changed_fraction) : '–';
  switch (state) {
    case 'used': return { state, changed, text: 'Empty scene: picture in use — only what changed since it can be your hand.' };
    case 'stale': return { state, changed, text: 'Empty scene: the picture is out of date (most of the scene changed: light or camera moved) and is not used. Take a new one.' };
    case 'other_size': return { state, changed, text: 'Empty scene: the picture was taken at another frame size and is not used. Take a new one.' };
    case 'none': return { state, changed, text: 'Empty scene: no picture taken.' };
    default: return { state, changed, text: `Empty scene: the picture is not used (${state}).` };
  }
}

/** One sentence: what the recogniser sees. */
export function describe(obs) {
  if (!obs) return 'No frame yet.';
  if (obs.landmarks) return describeLandmarks(obs);
  const best = bestPresence(obs);
  // The learned check ran and found no hand among the skin regions.
  if (best != null && obs.no_pose === 'NoHand') {
    const n = obs.candidates.length;
    return `I see skin (${n} region${n === 1 ? '' : 's'}) but the learned check finds no hand in ${n === 1 ? 'it' : 'them'} (best ${presence(best)}): hold the hand up, inside the frame.`;
  }
  switch (obs.no_pose) {
    case 'NoSkin':
      if (obs.mask && obs.mask.background === 'used') return 'Nothing skin-coloured has changed since the picture of the empty scene: show your hand to the camera.';
      return 'I see no skin-coloured pixels: check the light, or calibrate the skin colour.';
    case 'NoHand': {
      const n = obs.candidates.length;
      return `I see skin (${n} region${n === 1 ? '' : 's'}) but nothing shaped like a hand: hold the hand up, inside the frame.`;
    }
    case 'Fist': return 'I see a closed fist (no finger out): "no answer yet".';
    case 'TooManySegments': return `I see ${obs.hand ? obs.hand.segments.length : 'too many'} segments, more than a hand has: is something skin-coloured touching the hand?`;
    default: break;
  }
  const h = obs.hand;
  if (!h) return 'No hand.';
  const n = h.segments.length;
  let s = `I see ${n} finger${n === 1 ? '' : 's'} ${h.thumb ? 'with' : 'without'} the thumb`;
  if (n >= 2) {
    s += `, widest angle ${deg(h.theta_max_deg)}`;
    if (obs.threshold_deg != null) s += ` (threshold ${deg(obs.threshold_deg)})`;
  }
  if (obs.pose) s += ` → ${obs.pose}`;
  // The hand was too small for the working resolution and was read on a closer look.
  if (obs.closer_look) s += ' (the hand is small in the picture: read on a closer look; come nearer the camera)';
  return s;
}

/** Why the reading is not `target` (a PoseInfo) and what to change; '' when it is. */
export function why(obs, target, posesByLabel) {
  if (obs && obs.pose === target.label) return '';
  const see = describe(obs);
  const want = expected(target);
  const names = listWords(fingerNames(target.fingers));
  const h = obs && obs.hand;
  const T = target.label;
  if (!h || obs.no_pose === 'NoHand' || obs.no_pose === 'NoSkin') return `${see} For ${T} show ${names}.`;
  // With the learned check, the segments are the landmark fingers: the same advice holds.
  const n = h.segments.length;
  const advice = [];
  if (n !== want.n) {
    advice.push(`${T} needs ${want.n} finger${want.n === 1 ? '' : 's'} (${names}); I count ${n}`);
    if (n < want.n) advice.push('spread the fingers so each one stands apart');
    else advice.push('fold the others fully into the palm');
  }
  if (h.thumb !== want.thumb) {
    advice.push(want.thumb ? 'stick the thumb out to the side' : 'fold the thumb across the palm');
  }
  if (n === want.n && h.thumb === want.thumb) {
    const rule = angleRule(target);
    if (rule) {
      const th = deg(rule.threshold);
      const ends = fingerNames(target.fingers);
      const pair = listWords([ends[0], ends[ends.length - 1]]);
      advice.push(rule.above
        ? `spread ${pair} past ${th}`
        : `keep ${pair} closer together, ${th} or less`);
    } else {
      advice.push(`show ${names}`);
    }
  }
  const got = obs.pose ? posesByLabel[obs.pose] : null;
  const twin = got && got.twin === T ? ` (${got.label} is ${T}'s twin: ${target.distinguish})` : '';
  return `${see}; for ${T} ${advice.join(', ')}.${twin}`;
}

// The camera image of the latest live frame (the server's JPEG, hot pixels
// already tinted) with the tracked features as small green circles. Offline
// runs have no images, so the panel shows the replayed frame's state instead.
import { trackCanvasSize } from './canvas_size.js';

const FEATURE_COLOUR = '#22ff44';
const BACKGROUND = '#05070a';

export class VideoView {
  constructor(canvas) {
    this.canvas = canvas;
    this.context = canvas.getContext('2d');
    this.image = null;     // the decoded image of `frame`
    this.frame = null;
    this.offlineFrame = undefined; // set in offline mode: the text card replaces the video
    this.decoding = false; // one decode at a time; frames arriving meanwhile replace `queued`
    this.queued = null;
    this.framesDrawn = 0;
    trackCanvasSize(canvas, () => this.draw());
  }

  showFrame(frame) {
    if (!frame.jpeg) return;
    this.queued = frame;
    if (!this.decoding) this.decodeQueued();
  }

  // Decoding off the main thread (img.decode) and dropping frames that are
  // superseded before their turn keeps the view current when the tablet is slow.
  async decodeQueued() {
    this.decoding = true;
    while (this.queued) {
      const frame = this.queued;
      this.queued = null;
      const image = new Image();
      image.src = `data:image/jpeg;base64,${frame.jpeg}`;
      try {
        await image.decode();
        this.image = image;
        this.frame = frame;
        this.draw();
      } catch {
        console.warn(`frame ${frame.seq}: the JPEG does not decode`);
      }
    }
    this.decoding = false;
  }

  // Offline: frame is an element of slam.json `frames` (or null before the first).
  showOfflineState(frame) {
    this.offlineFrame = frame;
    this.draw();
  }

  draw() {
    const c = this.context;
    c.fillStyle = BACKGROUND;
    c.fillRect(0, 0, this.canvas.width, this.canvas.height);
    if (this.offlineFrame !== undefined) this.drawOfflineCard();
    else if (this.image) this.drawImageWithFeatures();
    else this.drawMessage(['waiting for video…']);
  }

  drawImageWithFeatures() {
    const { image, frame } = this;
    const scale = Math.min(this.canvas.width / image.naturalWidth, this.canvas.height / image.naturalHeight);
    const width = image.naturalWidth * scale;
    const height = image.naturalHeight * scale;
    const left = (this.canvas.width - width) / 2;
    const top = (this.canvas.height - height) / 2;
    const c = this.context;
    c.drawImage(image, left, top, width, height);
    // Features are in the frame's pixels, which may differ from the JPEG's if the server scaled it.
    const sx = width / (frame.width || image.naturalWidth);
    const sy = height / (frame.height || image.naturalHeight);
    const ratio = window.devicePixelRatio || 1;
    c.strokeStyle = FEATURE_COLOUR;
    c.lineWidth = 1.5 * ratio;
    const features = frame.features || [];
    c.beginPath();
    for (let i = 0; i + 1 < features.length; i += 2) {
      const x = left + features[i] * sx;
      const y = top + features[i + 1] * sy;
      c.moveTo(x + 3 * ratio, y);
      c.arc(x, y, 3 * ratio, 0, 2 * Math.PI);
    }
    c.stroke();
    this.framesDrawn++;
  }

  drawOfflineCard() {
    const f = this.offlineFrame;
    const lines = ['no video (offline replay)'];
    if (f) {
      lines.push(`frame ${f.index}   t ${f.t.toFixed(2)} s`, `state ${f.state}`);
      if (f.tracked !== undefined) lines.push(`tracked ${f.tracked} of ${f.keypoints ?? '?'} keypoints`);
      if (f.map !== undefined) lines.push(`map ${f.map}${f.keyframe ? '   new keyframe' : ''}`);
    }
    this.drawMessage(lines);
  }

  drawMessage(lines) {
    const c = this.context;
    const ratio = window.devicePixelRatio || 1;
    const size = 14 * ratio;
    c.font = `${size}px sans-serif`;
    c.textAlign = 'center';
    c.textBaseline = 'middle';
    const top = this.canvas.height / 2 - ((lines.length - 1) * size * 1.5) / 2;
    lines.forEach((line, i) => {
      c.fillStyle = i === 0 ? '#94a3b8' : '#e2e8f0';
      c.fillText(line, this.canvas.width / 2, top + i * size * 1.5);
    });
    c.textAlign = 'start';
    c.textBaseline = 'alphabetic';
  }
}

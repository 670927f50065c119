// The offline replay control: a time slider over the trajectory's time range
// and a play/pause button. It only says which time to show (onTime); the
// views decide what that time means for them.

const SLIDER_STEPS = 10000;

export class Timeline {
  constructor(root, [t0, t1], onTime) {
    this.range = [t0, t1];
    this.onTime = onTime;
    this.slider = root.querySelector('[data-role=slider]');
    this.playButton = root.querySelector('[data-role=play]');
    this.speedSelect = root.querySelector('[data-role=speed]');
    this.label = root.querySelector('[data-role=time]');
    this.playing = false;
    this.slider.max = String(SLIDER_STEPS);
    this.slider.addEventListener('input', () => { this.pause(); this.show(this.timeOfSlider()); });
    this.playButton.addEventListener('click', () => (this.playing ? this.pause() : this.play()));
    root.hidden = false;
  }

  // Moves the slider to t (clamped to the range) and shows that time.
  setTime(t) {
    const [t0, t1] = this.range;
    const clamped = Math.min(t1, Math.max(t0, t));
    this.slider.value = String(t1 > t0 ? Math.round(((clamped - t0) / (t1 - t0)) * SLIDER_STEPS) : 0);
    this.show(clamped);
  }

  show(t) {
    this.t = t;
    this.label.textContent = `${(t - this.range[0]).toFixed(1)} / ${(this.range[1] - this.range[0]).toFixed(1)} s`;
    this.onTime(t);
  }

  timeOfSlider() {
    const [t0, t1] = this.range;
    return t0 + (Number(this.slider.value) / SLIDER_STEPS) * (t1 - t0);
  }

  // Plays at the chosen speed from the current time (from the start when at the end).
  play() {
    if (this.t >= this.range[1]) this.setTime(this.range[0]);
    this.playing = true;
    this.playButton.textContent = '❚❚';
    let last = performance.now();
    const step = (now) => {
      if (!this.playing) return;
      const t = this.t + ((now - last) / 1000) * Number(this.speedSelect.value);
      last = now;
      this.setTime(t);
      if (t >= this.range[1]) this.pause(); else requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  }

  pause() {
    this.playing = false;
    this.playButton.textContent = '▶';
  }
}

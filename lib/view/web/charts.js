// A small scrolling line chart on a canvas: the last `capacity` values of a few series.
"use strict";

class LineChart {
  constructor(canvas, { title, unit, series, capacity = 300 }) {
    this.canvas = canvas;
    this.context = canvas.getContext("2d");
    this.title = title;
    this.unit = unit;
    this.series = series.map((s) => ({ ...s, values: [] }));
    this.capacity = capacity;
    this.dirty = true;
  }

  push(seriesIndex, value) {
    if (!Number.isFinite(value)) return;
    const values = this.series[seriesIndex].values;
    values.push(value);
    if (values.length > this.capacity) values.shift();
    this.dirty = true;
  }

  draw() {
    if (!this.dirty) return;
    this.dirty = false;
    const { context: g, canvas } = this;
    const width = canvas.width, height = canvas.height;
    const left = 40, right = 8, top = 20, bottom = 14;
    g.clearRect(0, 0, width, height);
    const all = this.series.flatMap((s) => s.values);
    // The scale starts at zero and ends a little above the largest value shown.
    const max = Math.max(1e-9, ...all) * 1.15;
    g.font = "11px sans-serif";
    g.fillStyle = "#8c96a3";
    g.fillText(this.title, left, 13);
    g.strokeStyle = "#2c333d";
    g.lineWidth = 1;
    for (let i = 0; i <= 4; ++i) {
      const y = top + ((height - top - bottom) * i) / 4;
      g.beginPath();
      g.moveTo(left, y);
      g.lineTo(width - right, y);
      g.stroke();
      g.fillText(((max * (4 - i)) / 4).toFixed(max < 10 ? 1 : 0), 4, y + 4);
    }
    g.fillText(this.unit, 4, height - 2);
    let legendX = width - right;
    for (const s of [...this.series].reverse()) {
      const last = s.values.length ? s.values[s.values.length - 1] : NaN;
      const text = `${s.name} ${Number.isFinite(last) ? last.toFixed(1) : "-"}`;
      legendX -= g.measureText(text).width + 14;
      g.fillStyle = s.color;
      g.fillRect(legendX, 6, 8, 8);
      g.fillText(text, legendX + 11, 14);
    }
    for (const s of this.series) {
      if (s.values.length < 2) continue;
      g.strokeStyle = s.color;
      g.lineWidth = 1.5;
      g.beginPath();
      s.values.forEach((v, i) => {
        const x = left + ((width - left - right) * i) / (this.capacity - 1);
        const y = height - bottom - ((height - top - bottom) * v) / max;
        if (i === 0) g.moveTo(x, y);
        else g.lineTo(x, y);
      });
      g.stroke();
    }
  }
}

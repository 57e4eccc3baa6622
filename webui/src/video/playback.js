// Plays a recorded clip (a blob URL) in the player's <video> element: load, find the first frame's media time,
// seek to a capture time, play or hold.

/** Resolve on `event` of `target`, reject on its "error" or after `timeoutMs`. */
function once(target, event, timeoutMs) {
  return new Promise((resolve, reject) => {
    const done = (fn, arg) => {
      clearTimeout(timer);
      target.removeEventListener(event, ok);
      target.removeEventListener("error", bad);
      fn(arg);
    };
    const ok = () => done(resolve);
    const bad = () => done(reject, new Error(`the clip could not be played (${event})`));
    const timer = setTimeout(() => done(reject, new Error(`the clip did not load in time (${event})`)), timeoutMs);
    target.addEventListener(event, ok);
    target.addEventListener("error", bad);
  });
}

/** The media time of the first frame presented, else the element's current time after `waitMs`. */
function firstFrameTime(video, waitMs) {
  if (!("requestVideoFrameCallback" in video)) return Promise.resolve(video.currentTime);
  return new Promise((resolve) => {
    const timer = setTimeout(() => resolve(video.currentTime), waitMs);
    video.requestVideoFrameCallback((_now, metadata) => {
      clearTimeout(timer);
      resolve(metadata.mediaTime);
    });
  });
}

/**
 * Load `clip` ({url, clock}) into `video` and show the frame captured at `atMs`: the clock learns the media time
 * of the clip's first frame (an MP4 may start past 0), then the element seeks there; `play` starts playback.
 */
export async function showClip(video, clip, atMs, play, timeoutMs = 10000) {
  video.srcObject = null;
  video.autoplay = false; // a held replay stays held
  video.src = clip.url;
  await once(video, "loadeddata", timeoutMs);
  // Chromium puts the element at its first frame's media time once loaded (an MP4 from the recorder starts at
  // 1 s); at 0 it may still be before it: then the first frame presented tells
  clip.clock.firstMediaS = video.currentTime > 0 ? video.currentTime : await firstFrameTime(video, 300);
  const target = clip.clock.mediaTime(atMs);
  if (Math.abs(video.currentTime - target) > 1e-3) {
    const seeked = once(video, "seeked", timeoutMs);
    video.currentTime = target;
    await seeked;
  }
  if (play) await video.play().catch(() => {});
  else video.pause();
}

/** Stop showing a clip. */
export function clearClip(video) {
  video.pause();
  video.removeAttribute("src");
  video.load();
  video.autoplay = true; // live video plays as it comes
}

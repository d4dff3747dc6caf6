// Reconnect: the server stops (SIGTERM: every session gets server_shutdown, close 1001) and starts
// again on the same port; both pages notice, retry with backoff and come back by themselves.
// Before that, a third user is refused by the full room (--max-users-per-room 2).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, launchBrowser, waitConnected, waitAvatars, waitFor, state, status, roomName, sleep } from './helpers.mjs';

test('reconnect: after a server restart on the same port both pages come back', { timeout: 90000 }, async () => {
  const args = ['--max-users-per-room', '2'];
  let server = await startServer({ args });
  const port = server.port;
  const browser = await launchBrowser();
  try {
    const room = roomName('re');
    const pages = [await browser.newPage(), await browser.newPage()];
    await Promise.all(pages.map((p, i) => p.goto(`${server.url}/?room=${room}&name=P${i}&mirror=0`)));
    const before = await Promise.all(pages.map((p) => waitConnected(p)));
    await Promise.all(pages.map((p) => waitAvatars(p, 2)));

    // A third user is refused (the room holds two): a clear message, no retrying.
    const third = await browser.newPage();
    await third.goto(`${server.url}/?room=${room}&name=P2`);
    await waitFor(() => status(third).then((s) => s === 'error'), { timeout: 15000, what: 'room_full refusal' });
    assert.match(await third.textContent('#join-message'), /This room is full.*room_full/);
    await third.close();

    await server.stop();
    // Both see the connection go and say so.
    await Promise.all(pages.map((p) => waitFor(() => status(p).then((s) => s === 'connecting'),
      { timeout: 10000, what: 'connecting after the server stopped' })));
    assert.match(await pages[0].textContent('#status'), /reconnecting/);
    await sleep(1500);  // a few failed attempts while nobody listens

    server = await startServer({ port, args });
    const t0 = Date.now();
    const after = await Promise.all(pages.map((p) => waitConnected(p, 20000)));
    console.log(`both pages reconnected ${Date.now() - t0} ms after the server came back`);
    for (let i = 0; i < 2; i++) assert.equal(after[i].room, room, 'same room again');
    assert.notEqual(after[0].id, after[1].id);
    assert.equal(before.length, 2);
    // The room is whole again: each page shows both avatars, posed from the new server's snapshots.
    const s = await Promise.all(pages.map((p) => waitAvatars(p, 2)));
    for (const st of s) assert.equal(st.peers.length, 1);
  } finally {
    await browser.close();
    await server.stop();
  }
});

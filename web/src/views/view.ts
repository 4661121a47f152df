// A view of the dashboard: mounted into the main area for a route (#/live, #/cameras, ...); it
// returns the function that tears it down (timers, sockets listeners, maps).
export type Unmount = () => void;
export type View = (root: HTMLElement, params: string[]) => Unmount;

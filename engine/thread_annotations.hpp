// Clang's thread-safety analysis (-Wthread-safety, on in the clang builds: the sanitizer presets):
// the attributes that say which mutex guards which state and which functions need it held, and a
// mutex, a scoped lock and a condition variable that carry them, since libstdc++'s std::mutex
// does not. With another compiler the attributes are nothing and the types are thin wrappers
// around std::mutex, std::unique_lock and std::condition_variable, with no cost.
//
// The macros follow the names of LevelDB's port/thread_annotations.h and Clang's documentation
// (https://clang.llvm.org/docs/ThreadSafetyAnalysis.html):
//   int hits_ GUARDED_BY(mutex_);              read or written only with mutex_ held
//   void Flush() REQUIRES(mutex_);             called with mutex_ held
//   void Stop() EXCLUDES(mutex_);              called without (it takes it)
// A condition variable is waited on in a loop whose test the analysis sees under the lock:
//   MutexLock lock(&mutex_);
//   while (queue_.empty() && !stopping_) wakeup_.Wait(lock);
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>

#if defined(__clang__)
#define CAMPOS_THREAD_ANNOTATION(x) __attribute__((x))
#else
#define CAMPOS_THREAD_ANNOTATION(x)
#endif

#define CAPABILITY(x) CAMPOS_THREAD_ANNOTATION(capability(x))
#define SCOPED_CAPABILITY CAMPOS_THREAD_ANNOTATION(scoped_lockable)
#define GUARDED_BY(x) CAMPOS_THREAD_ANNOTATION(guarded_by(x))
#define PT_GUARDED_BY(x) CAMPOS_THREAD_ANNOTATION(pt_guarded_by(x))
#define ACQUIRED_BEFORE(...) CAMPOS_THREAD_ANNOTATION(acquired_before(__VA_ARGS__))
#define ACQUIRED_AFTER(...) CAMPOS_THREAD_ANNOTATION(acquired_after(__VA_ARGS__))
#define REQUIRES(...) CAMPOS_THREAD_ANNOTATION(requires_capability(__VA_ARGS__))
#define ACQUIRE(...) CAMPOS_THREAD_ANNOTATION(acquire_capability(__VA_ARGS__))
#define RELEASE(...) CAMPOS_THREAD_ANNOTATION(release_capability(__VA_ARGS__))
#define TRY_ACQUIRE(...) CAMPOS_THREAD_ANNOTATION(try_acquire_capability(__VA_ARGS__))
#define EXCLUDES(...) CAMPOS_THREAD_ANNOTATION(locks_excluded(__VA_ARGS__))
#define ASSERT_CAPABILITY(x) CAMPOS_THREAD_ANNOTATION(assert_capability(x))
#define RETURN_CAPABILITY(x) CAMPOS_THREAD_ANNOTATION(lock_returned(x))
#define NO_THREAD_SAFETY_ANALYSIS CAMPOS_THREAD_ANNOTATION(no_thread_safety_analysis)

namespace campos {

class CondVar;
class MutexLock;

// A std::mutex the analysis knows. Not copyable or movable; lock it through MutexLock.
class CAPABILITY("mutex") Mutex {
 public:
  Mutex() = default;
  Mutex(const Mutex&) = delete;
  Mutex& operator=(const Mutex&) = delete;

  void Lock() ACQUIRE() { mutex_.lock(); }
  void Unlock() RELEASE() { mutex_.unlock(); }
  bool TryLock() TRY_ACQUIRE(true) { return mutex_.try_lock(); }

 private:
  friend class MutexLock;
  std::mutex mutex_;
};

// Holds a Mutex for its scope (std::unique_lock underneath, so a CondVar can wait on it).
class SCOPED_CAPABILITY MutexLock {
 public:
  explicit MutexLock(Mutex* mutex) ACQUIRE(mutex) : lock_(mutex->mutex_) {}
  ~MutexLock() RELEASE() = default;
  MutexLock(const MutexLock&) = delete;
  MutexLock& operator=(const MutexLock&) = delete;

 private:
  friend class CondVar;
  std::unique_lock<std::mutex> lock_;
};

// A condition variable waited on with a MutexLock held. Wake-ups may be spurious: wait in a loop
// on the condition (see the top of this file).
class CondVar {
 public:
  void Wait(MutexLock& lock) { cv_.wait(lock.lock_); }
  // False when `deadline` passed first.
  template <class Clock, class Duration>
  bool WaitUntil(MutexLock& lock, const std::chrono::time_point<Clock, Duration>& deadline) {
    return cv_.wait_until(lock.lock_, deadline) == std::cv_status::no_timeout;
  }
  // False when `timeout` passed first.
  template <class Rep, class Period>
  bool WaitFor(MutexLock& lock, const std::chrono::duration<Rep, Period>& timeout) {
    return cv_.wait_for(lock.lock_, timeout) == std::cv_status::no_timeout;
  }
  void NotifyOne() { cv_.notify_one(); }
  void NotifyAll() { cv_.notify_all(); }

 private:
  std::condition_variable cv_;
};

}  // namespace campos
